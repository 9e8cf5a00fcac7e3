from agents.wire.messages import HaltReason, Pose2D, RobotAutomatonState, RobotRole, RobotState
from fleetd.station.events import EventLog
from fleetd.station.fleet import Fleet


def state(rid, t, halt=HaltReason.NONE, role=RobotRole.FOLLOWER, x=0.0):
    return RobotState(stamp_s=t, robot_id=rid, role=role, pose=Pose2D(x_m=x, y_m=0.0, yaw_rad=0.0), v_mps=0.0,
                      omega_radps=0.0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.001, halt=halt,
                      automaton=RobotAutomatonState.STATIONARY)


def kinds(log):
    return [(e.event.kind, getattr(e.event, "robot_id", None)) for e in log.after(0)]


def test_presence_joined_lost_back():
    log = EventLog()
    fleet = Fleet(log)
    fleet.on_presence("r1", True, 0.0)
    fleet.on_presence("r1", True, 0.5)          # no change: nothing recorded
    fleet.on_presence("r1", False, 1.0)
    fleet.on_presence("r1", False, 1.5)
    fleet.on_presence("r1", True, 4.0)
    assert kinds(log) == [("robot_joined", "r1"), ("robot_lost", "r1"), ("robot_back", "r1")]
    assert log.after(2)[0].event.away_s == 3.0 and log.after(2)[0].stamp_s == 4.0


def test_a_robot_that_stops_itself_and_moves_again_is_recorded_once_each():
    log = EventLog()
    fleet = Fleet(log)
    fleet.on_presence("r2", True, 0.0)
    fleet.on_state(state("r2", 0.1), 0.1)
    fleet.on_state(state("r2", 0.2, HaltReason.STATION_LOST), 0.2)
    fleet.on_state(state("r2", 0.3, HaltReason.STATION_LOST), 0.3)
    fleet.on_state(state("r2", 0.25), 0.35)                 # older report: ignored
    fleet.on_state(state("r2", 0.4), 0.4)
    assert kinds(log) == [("robot_joined", "r2"), ("watchdog_stop", "r2"), ("watchdog_clear", "r2")]
    assert log.after(1)[0].event.reason == "station_lost" and log.after(2)[0].event.was == "station_lost"


def test_roles_and_who_reported():
    fleet = Fleet(EventLog())
    for rid in ("r2", "r1", "r3"):
        fleet.on_presence(rid, True, 0.0)
    assert not fleet.all_reported() and fleet.leader() is None
    fleet.on_state(state("r1", 0.1, role=RobotRole.LEADER), 0.1)
    fleet.on_state(state("r2", 0.1, x=-2.0), 0.1)
    fleet.on_state(state("r3", 0.1, x=-4.0), 0.1)
    assert fleet.all_reported() and fleet.leader().robot_id == "r1"
    assert [r.robot_id for r in fleet.followers()] == ["r2", "r3"]
    fleet.on_presence("r3", False, 1.0)
    assert [r.robot_id for r in fleet.active()] == ["r1", "r2"] and len(fleet.positions()) == 3


MEMBERS = {"r1": RobotRole.LEADER, "r2": RobotRole.FOLLOWER, "r3": RobotRole.FOLLOWER}


def test_a_forged_robot_claiming_the_lead_is_refused_once_and_never_listed():
    """Issue 13's attack: a robot "a0" (it sorts before r1) that declares presence and a leader
    state became the leader.  With the membership it is refused, reported once, and not listed."""
    log = EventLog()
    fleet = Fleet(log, MEMBERS)
    for rid in MEMBERS:
        fleet.on_presence(rid, True, 0.0)
        fleet.on_state(state(rid, 0.0, role=MEMBERS[rid]), 0.0)
    for k in range(50):
        fleet.on_presence("a0", True, 0.1 * k)
        fleet.on_state(state("a0", 0.1 * k, role=RobotRole.LEADER), 0.1 * k)
    assert "a0" not in fleet.robots and fleet.refused == 100
    assert [r.robot_id for r in fleet.active()] == ["r1", "r2", "r3"] and fleet.leader().robot_id == "r1"
    assert [k for k in kinds(log) if k[1] == "a0"] == [("robot_refused", "a0")]


def test_roles_come_from_the_membership_not_the_robots_claim():
    fleet = Fleet(EventLog(), MEMBERS)
    fleet.on_presence("r2", True, 0.0)
    fleet.on_state(state("r2", 0.0, role=RobotRole.LEADER), 0.0)          # a follower's board claims the lead
    assert fleet.leader() is None and [r.robot_id for r in fleet.followers()] == ["r2"]


def test_robots_gone_from_the_bus_expire_and_a_ghost_flood_does_not_pile_up():
    log = EventLog()
    fleet = Fleet(log, forget_after_s=60.0)                # open membership: any id is taken
    fleet.on_presence("r1", True, 0.0)
    fleet.on_state(state("r1", 0.0), 0.0)
    for k in range(3000):                                  # forged states, no presence
        fleet.on_state(state(f"ghost{k}", 1.0), 1.0)
    fleet.on_presence("r2", True, 0.0)
    fleet.on_presence("r2", False, 0.0)                    # gone at t = 0: kept for forget_after_s
    fleet.expire(30.0)
    assert len(fleet.robots) == 3002
    fleet.expire(70.0)
    assert sorted(fleet.robots) == ["r1"]                  # online robots stay
    assert ("robot_lost", "r2") in kinds(log)              # the history keeps what left


def test_the_membership_is_checked():
    import pytest

    from fleetd.config.station import FleetConfig

    assert FleetConfig().members() is None
    ok = FleetConfig(robots=[{"id": "r1", "role": "leader"}, {"id": "r2", "role": "follower"}])
    assert ok.members() == {"r1": RobotRole.LEADER, "r2": RobotRole.FOLLOWER}
    with pytest.raises(ValueError, match="exactly one leader, got 2"):
        FleetConfig(robots=[{"id": "r1", "role": "leader"}, {"id": "r2", "role": "leader"}])
    with pytest.raises(ValueError, match="exactly one leader, got 0"):
        FleetConfig(robots=[{"id": "r2", "role": "follower"}])
    with pytest.raises(ValueError, match="unique"):
        FleetConfig(robots=[{"id": "r1", "role": "leader"}, {"id": "r1", "role": "follower"}])
