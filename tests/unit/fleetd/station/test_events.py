import dataclasses

import pytest

from fleetd.station import events as ev
from fleetd.station.events import EVENT_KINDS, EventLog, GoalRefused, RobotLost


def test_numbered_from_one_and_paged_after_a_cursor():
    log = EventLog()
    assert log.after(0) == [] and log.first_seq == 1 and log.last_seq == 0
    for k in range(5):
        log.record(RobotLost(f"r{k}"), float(k))
    assert [e.seq for e in log.after(0)] == [1, 2, 3, 4, 5]
    assert [e.seq for e in log.after(2)] == [3, 4, 5]
    assert [e.seq for e in log.after(2, limit=2)] == [3, 4]
    assert log.after(5) == [] and log.after(99) == []
    assert [e.stamp_s for e in log.after(3)] == [3.0, 4.0]


def test_bounded_the_oldest_go_first_and_the_reader_can_tell():
    log = EventLog(capacity=3)
    for k in range(7):
        log.record(RobotLost(f"r{k}"), float(k))
    assert log.first_seq == 5 and log.last_seq == 7
    assert [e.seq for e in log.after(0)] == [5, 6, 7]     # 1..4 were dropped: first_seq > cursor + 1
    assert [e.seq for e in log.after(5)] == [6, 7]
    assert log.counts["robot_lost"] == 7


def test_filter_by_kind():
    log = EventLog()
    log.record(RobotLost("a"), 0.0)
    log.record(GoalRefused(0, (1.0, 2.0), "is outside the map"), 1.0)
    log.record(RobotLost("b"), 2.0)
    assert [e.event.robot_id for e in log.after(0, kinds={"robot_lost"})] == ["a", "b"]
    assert [e.seq for e in log.of(GoalRefused)] == [2]


def test_every_kind_has_a_name_a_summary_and_plain_data():
    assert len(EVENT_KINDS) == len(ev.Event.__subclasses__())
    samples = {
        "coordinator_transition": ev.CoordinatorTransition("initial", "movement", "reform", "transform"),
        "operator_command": ev.OperatorCommand("start", False, "no goals queued", "initial"),
        "goals_added": ev.GoalsAdded(((1.0, 2.0),), False, ((3.0, 4.0),)),
        "goal_refused": ev.GoalRefused(0, (1.0, 2.0), "is outside the map"),
        "goal_reached": ev.GoalReached(0, (1.0, 2.0), 1),
        "route_planned": ev.RoutePlanned((1.0, 2.0), "jump_point", "new goal", False, 3, 12.5, 1.2, 40),
        "plan_failed": ev.PlanFailed((1.0, 2.0), "astar", "new goal", "no_path: none"),
        "planning_tables": ev.PlanningTablesReady(400, 320, 16, True, 120.0),
        "formation_chosen": ev.FormationChosen("column", "wedge", "auto", 1.0, 1.2),
        "robots_assigned": ev.RobotsAssigned("wedge", (("r2", -2.0, 2.0),)),
        "turn_reform": ev.TurnReform(1, (0.0, 4.0), 156.0),
        "reform_stalled": ev.ReformStalled(("r4",), 15.0),
        "robot_joined": ev.RobotJoined("r1"),
        "robot_lost": ev.RobotLost("r1"),
        "robot_refused": ev.RobotRefused("r9"),
        "group_held": ev.GroupHeld(("r2", "r3")),
        "leader_handed_over": ev.LeaderHandedOver("r1", "r3"),
        "leader_lost": ev.LeaderLost("r1", "no robot online has a lidar"),
        "mission_restored": ev.MissionRestored(3, 1, "keep_formation"),
        "robot_back": ev.RobotBack("r1", 3.0),
        "watchdog_stop": ev.WatchdogStop("r1", "station_lost"),
        "watchdog_clear": ev.WatchdogClear("r1", "station_lost"),
        "robot_faulted": ev.RobotFaulted("r3", "motor controller /dev/ttyACM0: not connected"),
        "robot_version_differs": ev.RobotVersionDiffers("r2", "0.1.0+a1", "0.1.0+b2"),
        "robot_incompatible": ev.RobotIncompatible("r2", "0.2.0", 2, "0.1.0", 1),
        "robot_rejoined": ev.RobotRejoined("r3", "operator"),
        "rejoin_refused": ev.RejoinRefused("r3", "motor controller /dev/ttyACM0: not connected"),
        "estop": ev.EStop(True, "operator stop"),
        "drone_mode": ev.DroneModeChanged("up", "GUIDED", True, "escort", "taking_off"),
        "drone_failed": ev.DroneBehaviourFailed("escort", "the vehicle disarmed on the ground"),
        "drone_progress": ev.DroneProgress("survey", "airborne at 2.1 m"),
        "drone_telemetry": ev.DroneTelemetryProblem("EXTENDED_SYS_STATE missing"),
        "map_updated": ev.MapUpdated(3, 2, 40),
        "map_tied": ev.MapTied(0.9, 12, 1.4, 2.1, 1.02, -1.0, 0.5),
        "map_tie_refused": ev.MapTieRefused("confidence 0.4 is below 0.75"),
        "collision": ev.CollisionReported("r1", "r2", "robot"),
    }
    assert set(samples) == set(EVENT_KINDS)   # a new kind gets a sample here
    for kind, e in samples.items():
        assert e.kind == kind and EVENT_KINDS[kind] is type(e)
        assert e.summary() and e.level in ("info", "warning")
        assert e.data() == dataclasses.asdict(e)
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(e, dataclasses.fields(e)[0].name, None)
    assert samples["operator_command"].level == "warning" and samples["estop"].level == "warning"


def test_rare_kinds_outlive_a_chatty_one_in_their_own_view():
    log = EventLog(capacity=4)
    log.record(GoalRefused(0, (1.0, 2.0), "is outside the map"), 0.0)
    for k in range(10):
        log.record(RobotLost(f"r{k}"), 1.0 + k)
    assert all(e.event.kind == "robot_lost" for e in log.after(0))       # the log itself moved on
    assert [e.seq for e in log.of(GoalRefused)] == [1]                    # the kind's own view did not
    assert [e.seq for e in log.of(GoalRefused, RobotLost)] == [1, 8, 9, 10, 11]
