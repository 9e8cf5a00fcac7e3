"""Real Zenoh sessions on loopback (peer mode, scouting off)."""
import threading

from agents.wire import SlotCommand, encode
from agents.wire.keys import FleetKeys
from agents.wire.messages import AutomatonInput, Pose2D
from tests.conftest import wait_for

KEYS = FleetKeys("test")


def cmd(seq):
    return SlotCommand(stamp_s=1.0, deadline_s=1.5, seq=seq, robot_id="r1", mode=AutomatonInput.MOVEMENT,
                       target=Pose2D(x_m=1, y_m=2, yaw_rad=0))


def test_typed_messages_cross_between_sessions(bus_mesh):
    a, b = bus_mesh(), bus_mesh()
    got = []
    b.subscribe(KEYS.robot_cmd("r1"), SlotCommand, lambda k, m: got.append((k, m)))
    wait_for(lambda: (a.publish(KEYS.robot_cmd("r1"), cmd(0)), got)[1], 10, "the link to come up")
    got.clear()
    for seq in range(1, 201):
        a.publish(KEYS.robot_cmd("r1"), cmd(seq), reliable=True)
    wait_for(lambda: sum(1 for _, m in got if m.seq) >= 200, 10, "200 commands")
    assert [m.seq for _, m in got if m.seq] == list(range(1, 201))   # seq 0: the link probes
    assert got[0][0] == "fleet/test/robot/r1/cmd"


def test_malformed_payloads_are_dropped_counted_and_the_subscriber_lives_on(bus_mesh):
    a, b = bus_mesh(), bus_mesh()
    got = []
    b.subscribe(KEYS.robot_cmd("r1"), SlotCommand, lambda k, m: got.append(m))
    wait_for(lambda: (a.publish(KEYS.robot_cmd("r1"), cmd(0)), got)[1], 10, "the link to come up")
    bad = [b"", b"garbage", b'{"kind": "slot_command"}', encode(cmd(1)).replace(b'"schema":1', b'"schema":7'),
           b"\xff\xfe\x00"]
    for payload in bad:
        a.put_bytes(KEYS.robot_cmd("r1"), payload)
    a.publish(KEYS.robot_cmd("r1"), cmd(2))
    wait_for(lambda: any(m.seq == 2 for m in got), 10, "the good command after the bad ones")
    assert b.drops.total == len(bad)
    reasons = b.drops.by_reason()
    assert reasons.get("version") == 1 and reasons.get("malformed", 0) >= 2


def test_handler_errors_do_not_stop_delivery(bus_mesh):
    a, b = bus_mesh(), bus_mesh()
    got = []

    def handler(_k, m):
        got.append(m.seq)
        if m.seq == 1:
            raise RuntimeError("bug in a handler")

    b.subscribe(KEYS.robot_cmd("r1"), SlotCommand, handler)
    wait_for(lambda: (a.publish(KEYS.robot_cmd("r1"), cmd(0)), got)[1], 10, "the link to come up")
    a.publish(KEYS.robot_cmd("r1"), cmd(1))
    a.publish(KEYS.robot_cmd("r1"), cmd(2))
    wait_for(lambda: 2 in got, 10, "delivery after a failing handler")


def test_presence_by_liveliness_tokens(bus_mesh):
    station = bus_mesh()
    events = []
    lock = threading.Lock()

    def on_change(key, alive):
        with lock:
            events.append((key, alive))

    station.watch_presence(KEYS.alive_all, on_change)
    agent = bus_mesh()
    agent.declare_presence(KEYS.alive_agent("r1"))
    wait_for(lambda: (KEYS.alive_agent("r1"), True) in events, 10, "r1 online")
    agent.close()
    wait_for(lambda: (KEYS.alive_agent("r1"), False) in events, 10, "r1 offline after its session closed")


def test_fleets_sharing_a_bus_do_not_hear_each_other(bus_mesh):
    a, b = bus_mesh("alpha"), bus_mesh("beta")
    alpha, beta = FleetKeys("alpha"), FleetKeys("beta")
    heard = []
    b.subscribe(beta.robot_cmd("r1"), SlotCommand, lambda k, m: heard.append((k, m.seq)))
    wait_for(lambda: (a.publish(beta.robot_cmd("r1"), cmd(0)), heard)[1], 10, "the link to come up")
    a.publish(alpha.robot_cmd("r1"), cmd(1))
    a.publish(beta.robot_cmd("r1"), cmd(2))
    wait_for(lambda: (beta.robot_cmd("r1"), 2) in heard, 10, "beta's command")
    assert all(key == beta.robot_cmd("r1") and seq != 1 for key, seq in heard)
