"""Issue 13's attacks by a peer on the bus against the running stack: a forged slot command
stamped far ahead (it had locked a robot out of the station and then driven it), a forged e-stop
release stamped far ahead (it had let a robot drive through an operator's e-stop, and made
fleetd's own release be ignored), and a forged robot claiming the lead (it had become the
leader).  None may do harm.

Each runs twice: on the secured bus (mutual TLS and the fleet's access control, what every
stack runs), where the attacker holds a valid certificate (the ``observer``'s, as a stolen tool
would) and its messages are refused by their receivers; and on a plain bus, where they arrive
and the agents' and fleetd's own checks must hold on their own."""
import pytest

from agents.wire.keys import FleetKeys
from agents.wire.messages import AutomatonInput, GroupCommand, Pose2D, SlotCommand
from tests.conftest import wait_for
from tests.e2e.conftest import Observer, start_stack

pytestmark = pytest.mark.e2e

FAR = 1e6      # seconds ahead of every clock of the stack


@pytest.fixture(params=["secured", "plain"])
def attacked(request, tmp_path):
    s = start_stack("default", tmp_path, secure=request.param == "secured")
    obs = Observer(s)
    yield s, obs
    obs.close()
    s.stop()


def _sniffed_epoch(stack, observer) -> int:
    """The station session's epoch, read off the bus as an attacker would (anyone on it may listen)."""
    from agents.wire.messages import StationHeartbeat

    beats = []
    observer.bus.subscribe(FleetKeys(stack.fleet).station_heartbeat, StationHeartbeat, lambda _k, m: beats.append(m))
    return wait_for(lambda: beats, 30, "a heartbeat to sniff")[-1].epoch


def _last(observer, rid):
    with observer.lock:
        states = observer.states.get(rid)
        return states[-1] if states else None


def test_forged_future_commands_lock_nobody_out_and_release_nothing(attacked):
    stack, observer = attacked
    keys = FleetKeys(stack.fleet)
    stack.wait_online(timeout_s=60)
    stack.start_mission()
    rid = stack.scenario.robots[1].id
    wait_for(lambda: (s := _last(observer, rid)) and s.last_cmd_seq > 0, 60, f"{rid} to take the station's commands")

    now = _last(observer, rid).stamp_s
    epoch = _sniffed_epoch(stack, observer)
    forged = SlotCommand(stamp_s=now + FAR, deadline_s=now + FAR + 0.5, seq=2 ** 62, epoch=epoch, robot_id=rid,
                         mode=AutomatonInput.MOVEMENT, target=Pose2D(x_m=40.0, y_m=40.0, yaw_rad=0.0))
    for _ in range(5):
        observer.bus.publish(keys.robot_cmd(rid), forged, reliable=True)
    seq_then = _last(observer, rid).last_cmd_seq
    # the station's next commands are still taken (a lockout would freeze last_cmd_seq), the forged never
    wait_for(lambda: _last(observer, rid).last_cmd_seq > seq_then + 5, 30, f"{rid} to keep taking the station's commands")
    with observer.lock:
        assert all(s.last_cmd_seq != 2 ** 62 for s in observer.states[rid])

    # the operator's e-stop; a forged release stamped far ahead must not move anybody
    status, _ = stack.request("POST", "/mission/stop")
    assert status == 200
    ids = [r.id for r in stack.scenario.robots]
    wait_for(lambda: all((s := _last(observer, r)) and s.halt.value == "estop" for r in ids), 30, "every robot e-stopped")
    now = max(_last(observer, r).stamp_s for r in ids)
    for _ in range(5):
        observer.bus.publish(keys.group_cmd, GroupCommand(stamp_s=now + FAR, seq=2 ** 62, epoch=epoch, estop=False),
                             reliable=True)
    stamp_after = now + 2.0                      # two seconds of the stack's clock later: still e-stopped
    wait_for(lambda: all(_last(observer, r).stamp_s > stamp_after for r in ids), 30, "two seconds to pass")
    with observer.lock:
        late = [s for r in ids for s in observer.states[r] if s.stamp_s > now + 0.2]
    assert late and all(s.halt.value == "estop" and s.cmd_v_mps == 0.0 for s in late)

    # and fleetd's own release (a new mission's start) still works
    stack.start_mission()
    wait_for(lambda: all(_last(observer, r).halt.value != "estop" for r in ids), 30, "fleetd's release to be taken")


def test_a_forged_robot_claiming_the_lead_is_refused(attacked):
    """A peer declares a robot's presence token and a leader state with an id that sorts before
    the real leader's: it had become the leader, and the followers formed round it.  On the
    secured bus the forgery never reaches fleetd; on a plain one fleetd takes its fleet from its
    config: the fake is refused (a `robot_refused` event).  Either way it is never listed, and
    the real leader stays the one commanded."""
    from agents.wire.messages import RobotAutomatonState, RobotRole, RobotState

    stack, observer = attacked
    keys = FleetKeys(stack.fleet)
    stack.wait_online(timeout_s=60)
    token = observer.bus.declare_presence(keys.alive_agent("a0"))
    try:
        leader = stack.scenario.leader.id
        now = wait_for(lambda: _last(observer, leader), 60, f"the observer to hear {leader}").stamp_s
        for k in range(20):
            fake = RobotState(stamp_s=now + 0.05 * k, robot_id="a0", role=RobotRole.LEADER,
                              pose=Pose2D(x_m=5.0, y_m=5.0, yaw_rad=0.0), v_mps=0.0, omega_radps=0.0,
                              var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.001,
                              automaton=RobotAutomatonState.STATIONARY)
            observer.bus.publish(keys.robot_state("a0"), fake, reliable=True)

        def refused():
            status, body = stack.request("GET", "/events?kind=robot_refused")
            return status == 200 and [e for e in body["events"] if e["data"]["robot_id"] == "a0"]
        if stack.credentials is None:
            events = wait_for(refused, 30, "fleetd to refuse robot a0")
            assert len(events) == 1
        stack.start_mission()
        if stack.credentials is not None:
            wait_for(lambda: (s := _last(observer, leader)) and s.last_cmd_seq > 0, 30, "the leader to be commanded")
            assert not refused(), "the secured bus let the forged state through to fleetd"
        status, fleet = stack.request("GET", "/fleet")
        assert status == 200
        assert sorted(r["robot_id"] for r in fleet["robots"]) == sorted(r.id for r in stack.scenario.robots)
        leaders = [r["robot_id"] for r in fleet["robots"] if r["role"] == "leader"]
        assert leaders == [stack.scenario.leader.id]
    finally:
        token.undeclare()
