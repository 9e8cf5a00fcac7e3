"""Issue 16 part 5: a robot whose driver reports a fault is out of the group (the others go on
with n - 1, a faulted leader hands over), and it comes back only on the operator's rejoin."""
import pytest

from agents.wire.messages import RobotRole
from fleetd.coordinator import CoordinatorState as CS
from fleetd.station import CommandRefused
from fleetd.station.events import LeaderHandedOver, RejoinRefused, RobotFaulted, RobotRejoined
from fleetd.station.robot_faults import REJOIN_WAIT_S
from tests.unit.fleetd.test_station import _fleet_station, state, station_with_fleet

FAULT = "motor controller /dev/ttyACM0: not connected (the port is missing: unplugged?)"


def faulted(rid, x, y, t, fault=FAULT, role=RobotRole.FOLLOWER):
    return state(rid, x, y, role=role, t=t).model_copy(update={"fault": fault})


def test_a_faulted_follower_leaves_the_group_and_the_rest_go_on_without_it():
    st = _fleet_station(lidars=("r1",))
    st.on_robot_state(faulted("r3", -2.0, 0.5, 1.0), 1.0)
    out = st.step(1.0)
    assert [(e.event.robot_id, e.event.fault) for e in st.events.of(RobotFaulted)] == [("r3", FAULT)]
    assert {c.robot_id for c in out.commands} == {"r1", "r2", "r4"}       # no command holds it: it stays stopped
    assert set(st.follower_offsets()) == {"r2", "r4"}                     # the shape re-filled with n - 1
    assert st.coordinator.state in (CS.REFORM, CS.KEEP_FORMATION)
    assert (-2.0, 0.5) in [tuple(p) for p in st.fleet.positions()]       # still an obstacle to the others


def test_a_faulted_leader_hands_over_to_a_robot_with_a_lidar():
    st = _fleet_station(lidars=("r1", "r3"))
    st.on_robot_state(faulted("r1", 0.0, 0.0, 1.0, role=RobotRole.LEADER), 1.0)
    st.step(1.0)
    assert st.fleet.leader().robot_id == "r3"
    assert [(e.event.lost, e.event.leader) for e in st.events.of(LeaderHandedOver)] == [("r1", "r3")]


def test_a_fault_gone_by_itself_under_way_keeps_the_robot_out_until_the_rejoin():
    st = _fleet_station(lidars=("r1",))
    st.on_robot_state(faulted("r3", -2.0, 0.5, 1.0), 1.0)
    st.step(1.0)
    st.on_robot_state(state("r3", -2.0, 0.5, t=2.0), 2.0)               # the device is back
    out = st.step(2.0)
    assert "r3" not in {c.robot_id for c in out.commands} and st.fleet.robots["r3"].benched == FAULT
    st.rejoin("r3", 2.5)
    out = st.step(2.5)
    assert [(r.robot_id, r.epoch) for r in out.rejoins] == [("r3", st.safety.epoch)]
    assert not st.step(2.55).rejoins                                     # sent once
    st.on_robot_state(state("r3", -2.0, 0.5, t=2.4), 2.6)                 # made before the rejoin: not yet
    st.step(2.6)
    assert st.fleet.robots["r3"].benched is not None
    st.on_robot_state(state("r3", -2.0, 0.5, t=2.7), 2.7)
    out = st.step(2.7)
    assert st.fleet.robots["r3"].benched is None and "r3" in {c.robot_id for c in out.commands}
    assert [(e.event.robot_id, e.event.by) for e in st.events.of(RobotRejoined)] == [("r3", "operator")]


def test_a_rejoin_the_driver_cannot_follow_is_refused_in_the_log():
    st = _fleet_station(lidars=("r1",))
    st.on_robot_state(faulted("r3", -2.0, 0.5, 1.0), 1.0)
    st.step(1.0)
    st.rejoin("r3", 2.0)
    t = 2.0 + REJOIN_WAIT_S + 0.5
    st.on_robot_state(faulted("r3", -2.0, 0.5, t), t)
    st.step(t)
    assert [e.event.robot_id for e in st.events.of(RejoinRefused)] == ["r3"]
    assert st.fleet.robots["r3"].benched is not None and st.fleet.robots["r3"].rejoin_asked_s is None


def test_a_start_up_fault_that_clears_before_the_mission_needs_no_rejoin():
    st = station_with_fleet()
    st.on_robot_state(faulted("r2", -2.0, 0.0, 0.5, fault="gps: not up yet: gpsd not reachable"), 0.5)
    st.step(0.5)
    assert st.fleet.robots["r2"].benched
    st.on_robot_state(state("r2", -2.0, 0.0, t=1.0), 1.0)
    st.step(1.0)
    assert st.fleet.robots["r2"].benched is None
    assert [e.event.by for e in st.events.of(RobotRejoined)] == ["before the mission"]


def test_a_rejoin_of_a_robot_in_the_group_is_refused():
    st = station_with_fleet()
    with pytest.raises(CommandRefused, match="is in the group"):
        st.rejoin("r2", 1.0)


def test_a_follower_whose_way_passes_a_parked_robot_waits():
    """A robot out of the group stands where it stopped: a follower re-assigned to a slot past it
    (or at it) is held rather than sent through it (hil_mixed: r4 drove into r2, parked in HOLD)."""
    st = _fleet_station(lidars=("r1",))
    # keep formation, with r3 out of the group right in front of r4
    st.coordinator.restore(CS.KEEP_FORMATION, 1.0)
    st.on_robot_state(faulted("r3", -2.0, 0.5, 1.0), 1.0)
    leader = st.fleet.leader()
    followers = st.fleet.followers()
    r4 = next(r for r in followers if r.robot_id == "r4")
    slots = st.group.formation_slots(leader, followers, 1.0, None, st.fleet.parked())
    held = slots["r4"]
    from fleetd.station.group import _passes_near
    free = st.group.formation_slots(leader, followers, 1.0, None, [])["r4"]
    if _passes_near([(-2.0, 0.5)], r4.xy, (free.pose.x, free.pose.y), 1.0):
        assert held.speed_limit == 0.0 and (held.pose.x, held.pose.y) == pytest.approx(r4.xy)
    else:
        pytest.fail("the test's geometry does not put r3 in r4's way")


def test_a_group_under_way_re_forms_when_a_robot_goes_out_and_when_it_comes_back():
    st = _fleet_station(lidars=("r1",))
    st.coordinator.restore(CS.KEEP_FORMATION, 1.0)
    st.group.leave_reform()
    st.on_robot_state(faulted("r3", -2.0, 0.5, 1.0), 1.0)
    st.step(1.0)
    assert st.coordinator.state is CS.REFORM, "re-formed with n - 1"
    st.coordinator.restore(CS.KEEP_FORMATION, 2.0)
    st.rejoin("r3", 2.0)
    st.on_robot_state(state("r3", -2.0, 0.5, t=2.1), 2.1)
    st.step(2.1)
    assert st.fleet.robots["r3"].benched is None and st.coordinator.state is CS.REFORM, "and with n again"


def test_a_mission_does_not_start_with_its_leader_out_of_the_group():
    st = station_with_fleet()
    st.on_robot_state(faulted("r1", 0.0, 0.0, 0.5, fault="lidar /dev/rplidar: not up yet: no scan for 1.2 s",
                              role=RobotRole.LEADER), 0.5)
    st.step(0.5)
    st.set_goals([(5.0, 0.0)])
    with pytest.raises(CommandRefused, match="the leader r1 is out of the group: lidar"):
        st.start(0.6)
