"""The group as a concern: shape changes and assignments are recorded; the leader waits for laggards."""
import pytest

from agents.wire.messages import RobotRole
from fleetd.config import StationConfig
from fleetd.station.events import EventLog, FormationChosen, RobotsAssigned
from fleetd.station.fleet import Fleet
from fleetd.station.group import Group
from tests.unit.fleetd.test_station import state

CFG = StationConfig.model_validate({"map": {"bounds_m": [-20, -20, 40, 20]},
                                    "mission": {"spacing_m": 2.0, "lag_slowdown_m": 1.0, "lag_stop_m": 3.0}})


def group_and_fleet(n_followers=3):
    log = EventLog()
    fleet = Fleet(log)
    fleet.on_presence("r1", True, 0.0)
    fleet.on_state(state("r1", 0, 0, role=RobotRole.LEADER), 0.0)
    for k in range(n_followers):
        fleet.on_presence(f"r{k + 2}", True, 0.0)
        fleet.on_state(state(f"r{k + 2}", -2.0 * (k + 1), 0), 0.0)
    return Group(CFG.mission, CFG.planning, CFG.map.world_map(), log), fleet, log


def test_shape_changes_are_recorded_with_who_chose():
    group, _fleet, log = group_and_fleet()
    assert not group.set_shape("wedge", 1.0, "operator")        # already: nothing recorded
    assert group.set_shape("column", 2.0, "operator") and not group.auto
    group.formation.free_sides_m = (1.2, 0.9)
    assert group.set_shape("wedge", 3.0, "auto") and group.auto
    chosen = [(e.stamp_s, e.event) for e in log.of(FormationChosen)]
    assert chosen == [(2.0, FormationChosen("column", "wedge", "operator")),
                      (3.0, FormationChosen("wedge", "column", "auto", 1.2, 0.9))]
    with pytest.raises(ValueError, match="known"):
        group.set_shape("blob", 4.0, "operator")


def test_an_assignment_is_recorded_when_it_changes():
    group, fleet, log = group_and_fleet()
    leader, followers = fleet.leader(), fleet.followers()
    first = group.offsets(leader, followers, 0.0)
    group.offsets(leader, followers, 0.05)                       # same assignment: not again
    assigned = log.of(RobotsAssigned)
    assert len(assigned) == 1 and assigned[0].event.shape == "wedge"
    assert {rid: (dx, dy) for rid, dx, dy in assigned[0].event.slots} == first
    group.set_shape("column", 1.0, "operator")
    group.offsets(leader, followers, 1.0)
    assert [e.event.shape for e in log.of(RobotsAssigned)] == ["wedge", "column"]


def test_the_leader_slows_down_for_a_follower_lagging_and_waits_for_one_far_behind():
    group, _fleet, _log = group_and_fleet()
    for lag, factor in ((0.5, 1.0), (1.0, 1.0), (2.0, 0.5), (3.0, 0.0), (5.0, 0.0)):
        group.slot_errors = {"r2": 0.1, "r3": lag}
        assert group.leader_speed_factor() == pytest.approx(factor)
    group.clear_errors()
    assert group.leader_speed_factor() == 1.0
