"""Issue 13 part 1: the bus with mutual TLS and the fleet's access control, real Zenoh sessions
on loopback.  Only the station's commands, heartbeat and group command reach an agent, only the
simulator's clock; a stolen robot board (a valid certificate of another robot) forges nothing;
a peer without a certificate of the fleet's CA cannot open a link."""
import time

import pytest

from agents.config.bus import BusConfig
from agents.transport.bus import Bus
from agents.wire.keys import FleetKeys
from agents.wire.messages import (AutomatonInput, GroupCommand, Pose2D, RobotAutomatonState, RobotRole, RobotState,
                                  SimClock, SlotCommand, StationHeartbeat)
from fleetd.security.bus_credentials import BusCredentials
from tests.conftest import free_port, wait_for

KEYS = FleetKeys("sec")
ROBOTS = ("r1", "r2")


def cmd(seq, rid="r1"):
    return SlotCommand(stamp_s=1.0, deadline_s=1.5, seq=seq, robot_id=rid, mode=AutomatonInput.MOVEMENT,
                       target=Pose2D(x_m=1, y_m=2, yaw_rad=0))


def state(rid):
    return RobotState(stamp_s=1.0, robot_id=rid, role=RobotRole.FOLLOWER, pose=Pose2D(x_m=0, y_m=0, yaw_rad=0),
                      v_mps=0, omega_radps=0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.01,
                      automaton=RobotAutomatonState.STATIONARY)


@pytest.fixture
def secure_mesh(tmp_path):
    creds = BusCredentials(tmp_path / "bus")
    creds.create(["station", "sim", "observer", *ROBOTS])
    endpoints: list[str] = []
    buses: list[Bus] = []

    def join(name: str, creds_of: BusCredentials = creds, secure: bool = True) -> Bus:
        ep = f"tcp/127.0.0.1:{free_port()}"
        cfg = BusConfig(fleet="sec", listen=(ep,), connect=tuple(endpoints))
        if secure:
            cfg = creds_of.secure(cfg, name, ROBOTS)
        endpoints.append(cfg.listen[0])
        bus = Bus(cfg)
        buses.append(bus)
        return bus

    yield join, creds
    for bus in reversed(buses):
        bus.close()


def _heard(bus: Bus, key: str, kind):
    got = []
    bus.subscribe(key, kind, lambda _k, m: got.append(m))
    return got


def test_only_the_station_commands_a_robot_and_only_the_simulator_sets_its_clock(secure_mesh, tmp_path):
    join, creds = secure_mesh
    agent = join("r1")
    cmds, beats = _heard(agent, KEYS.robot_cmd("r1"), SlotCommand), _heard(agent, KEYS.station_heartbeat, StationHeartbeat)
    groups, clocks = _heard(agent, KEYS.group_cmd, GroupCommand), _heard(agent, KEYS.sim_clock, SimClock)
    peers = _heard(agent, KEYS.robot_state(), RobotState)
    station, sim, stolen, observer = join("station"), join("sim"), join("r2"), join("observer")
    wait_for(lambda: (station.publish(KEYS.robot_cmd("r1"), cmd(0)), cmds)[1], 20, "the station's link to the agent")
    wait_for(lambda: (stolen.publish(KEYS.robot_state("r2"), state("r2")), peers)[1], 20, "the stolen board's link")
    wait_for(lambda: (sim.publish(KEYS.sim_clock, SimClock(stamp_s=1.0, speed_factor=1.0, period_s=0.04)), clocks)[1],
             20, "the simulator's link")

    forged = [
        (KEYS.robot_cmd("r1"), cmd(2 ** 40)),
        (KEYS.station_heartbeat, StationHeartbeat(stamp_s=9.0, station_id="fake", coordinator_state="reform", seq=1)),
        (KEYS.group_cmd, GroupCommand(stamp_s=9.0, seq=9, estop=False)),
        (KEYS.sim_clock, SimClock(stamp_s=1e6, speed_factor=1.0, period_s=0.04)),
        (KEYS.robot_state("r1"), state("r1")),                 # r2's board claiming to be r1
    ]
    for bus in (stolen, observer):
        for key, msg in forged:
            bus.publish(key, msg)
    station.publish(KEYS.robot_cmd("r1"), cmd(7))
    station.publish(KEYS.station_heartbeat, StationHeartbeat(stamp_s=2.0, station_id="station", coordinator_state="reform", seq=2))
    station.publish(KEYS.group_cmd, GroupCommand(stamp_s=2.0, seq=1, estop=True))
    wait_for(lambda: any(c.seq == 7 for c in cmds) and beats and groups, 20, "the station's messages")
    time.sleep(1.0)      # time for anything forged to arrive, were it let through
    assert [c.seq for c in cmds if c.seq] == [7]
    assert [b.station_id for b in beats] == ["station"]
    assert [g.seq for g in groups] == [1]
    assert all(c.stamp_s == 1.0 for c in clocks)
    assert {s.robot_id for s in peers} == {"r2"}


def test_a_peer_without_a_fleet_certificate_cannot_join(secure_mesh, tmp_path):
    join, creds = secure_mesh
    agent = join("r1")
    cmds = _heard(agent, KEYS.robot_cmd("r1"), SlotCommand)
    station = join("station")
    wait_for(lambda: (station.publish(KEYS.robot_cmd("r1"), cmd(0)), cmds)[1], 20, "the station's link to the agent")
    rogue_ca = BusCredentials(tmp_path / "rogue")
    rogue_ca.create(["station"])                     # a "station" certificate of another CA
    impostor = join("station", creds_of=rogue_ca)
    plain = join("station", secure=False)            # no TLS at all (its endpoints are tcp/)
    time.sleep(2.0)
    assert str(impostor.session.info.zid()) not in {str(z) for z in agent.session.info.peers_zid()}
    assert not list(impostor.session.info.peers_zid()) and not list(plain.session.info.peers_zid())
    for bus in (impostor, plain):
        bus.publish(KEYS.robot_cmd("r1"), cmd(99))
    time.sleep(0.5)
    assert all(c.seq != 99 for c in cmds)


def test_credentials_keep_keys_private_and_refuse_a_config_mixing_plain_links(tmp_path):
    creds = BusCredentials(tmp_path / "bus")
    m = creds.create(["station", "r1"])[1]
    assert (m.private_key.stat().st_mode & 0o777) == 0o600 and (tmp_path / "bus" / "ca.key").stat().st_mode & 0o077 == 0
    cfg = creds.secure(BusConfig(fleet="sec", listen=("tcp/127.0.0.1:7000",)), "r1", ("r1",))
    assert cfg.listen == ("tls/127.0.0.1:7000",) and cfg.secure
    with pytest.raises(ValueError, match="tls/HOST:PORT"):
        BusConfig.model_validate({**cfg.model_dump(), "connect": ("tcp/127.0.0.1:7001",)})
    with pytest.raises(ValueError, match="needs bus.tls"):
        BusConfig(access={"robots": ["r1"]})


def test_across_machines_the_router_enforces_the_policy_on_its_clients_by_certificate_generation(tmp_path):
    """The deployed topology (docs/deploy.md): the station a router, the robots its clients.  A
    client's forged command never reaches another client; a certificate of a generation the
    policy does not name (rotated, revoked) sends and hears nothing."""
    from agents.config.bus import BusAccess, BusTls

    creds = BusCredentials(tmp_path / "bus")
    creds.create_ca()
    for name, cn in (("station", "station@1"), ("r1", "r1@1"), ("r2", "r2@2"), ("r2-old", "r2@1")):
        creds.add(name, common_name=cn)

    def tls(name):
        m = creds.member(name)
        return BusTls(root_ca_certificate=str(creds.ca_certificate), certificate=str(m.certificate),
                      private_key=str(m.private_key))

    ep = f"tls/127.0.0.1:{free_port()}"
    access = BusAccess(robots=ROBOTS, certificate_names={"station": "station@1", "r1": "r1@1", "r2": "r2@2"})
    station = Bus(BusConfig(fleet="sec", mode="router", listen=(ep,), tls=tls("station"), access=access))
    clients = {n: Bus(BusConfig(fleet="sec", mode="client", connect=(ep,), tls=tls(n)), router_wait_s=10)
               for n in ("r1", "r2", "r2-old")}
    try:
        at_r1 = _heard(clients["r1"], KEYS.robot_cmd("r1"), SlotCommand)
        at_station = _heard(station, KEYS.robot_state("*"), RobotState)
        at_old = _heard(clients["r2-old"], KEYS.robot_cmd("r2"), SlotCommand)
        wait_for(lambda: (station.publish(KEYS.robot_cmd("r1"), cmd(0)), at_r1)[1], 10, "the station's command")
        wait_for(lambda: (clients["r2"].publish(KEYS.robot_state("r2"), state("r2")), at_station)[1], 10, "r2's state")
        for k in range(1, 6):
            clients["r2"].publish(KEYS.robot_cmd("r1"), cmd(100 + k))             # a robot forging a command
            clients["r2-old"].publish(KEYS.robot_state("r2"), state("r2").model_copy(update={"stamp_s": 99.0}))
            station.publish(KEYS.robot_cmd("r2"), cmd(k, "r2"))
            time.sleep(0.1)
        time.sleep(0.5)
        assert all(m.seq < 100 for m in at_r1)
        assert all(s.stamp_s != 99.0 for s in at_station)
        assert at_old == []                 # the old generation hears nothing either
    finally:
        for b in clients.values():
            b.close()
        station.close()
