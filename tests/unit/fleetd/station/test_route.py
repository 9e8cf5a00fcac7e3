"""The leader's route as a concern: why each plan was made, failures recorded once, retries."""
import numpy as np

from agents.geometry import Pose
from fleetd.config import StationConfig
from fleetd.station.events import EventLog, PlanFailed, RoutePlanned
from fleetd.station.route import PLAN_RETRY_S, LeaderRoute

CFG = StationConfig.model_validate({
    "map": {"bounds_m": [-20, -20, 40, 20],
            # a closed ring: (17, 0) inside it cannot be reached
            "obstacles": [{"name": "ring_w", "polygon_m": [[14, -4], [15, -4], [15, 4], [14, 4]]},
                          {"name": "ring_e", "polygon_m": [[19, -4], [20, -4], [20, 4], [19, 4]]},
                          {"name": "ring_s", "polygon_m": [[14, -5], [20, -5], [20, -4], [14, -4]]},
                          {"name": "ring_n", "polygon_m": [[14, 4], [20, 4], [20, 5], [14, 5]]}]},
    "planner": "jump_point"})
HERE = Pose(0.0, 0.0, 0.0)


def route_and_log():
    log = EventLog()
    cfg = CFG
    return LeaderRoute(cfg, cfg.map.world_map(), log, stopwatch=lambda: 0.0), log


def test_a_new_goal_is_planned_once_and_kept_while_clear():
    route, log = route_and_log()
    assert route.ensure(HERE, 0.0, (10.0, 8.0), 0.0)
    assert route.ensure(HERE, 0.0, (10.0, 8.0), 0.1)          # same goal, nothing changed: no new plan
    planned = [e.event for e in log.of(RoutePlanned)]
    assert len(planned) == 1 and planned[0].reason == "new goal" and not planned[0].replan
    assert planned[0].planner == "jump_point" and planned[0].planning_ms == 0.0
    assert planned[0].length_m >= np.hypot(10, 8) - 1e-6 and route.waypoints[-1] == (10.0, 8.0)


def test_a_route_the_drone_map_blocks_is_replanned_with_its_reason():
    route, log = route_and_log()
    route.ensure(HERE, 0.0, (10.0, 0.0), 0.0)
    assert route.waypoints == [(10.0, 0.0)]
    route.set_drone_obstacles([np.array([[4.0, -2.0], [6.0, -2.0], [6.0, 2.0], [4.0, 2.0]])])
    assert route.ensure(HERE, 0.0, (10.0, 0.0), 0.5)
    last = log.of(RoutePlanned)[-1].event
    assert last.replan and last.reason == "the lidar or the drone map blocked the route" and route.replans == 1
    assert len(route.waypoints) > 1


def test_an_unreachable_goal_fails_once_in_the_log_and_is_retried():
    route, log = route_and_log()
    assert not route.ensure(HERE, 0.0, (17.0, 0.0), 0.0)
    assert not route.ensure(HERE, 0.0, (17.0, 0.0), 0.2)                  # within the retry period: not tried
    assert route.plan_info.count == 1
    assert not route.ensure(HERE, 0.0, (17.0, 0.0), PLAN_RETRY_S + 0.1)   # tried again, failed the same way
    assert route.plan_info.count == 2 and route.waypoints == []
    failed = [e.event for e in log.of(PlanFailed)]
    assert len(failed) == 1 and failed[0].reason == "new goal" and failed[0].error.startswith("no_path")


def test_every_re_plan_is_counted_and_timed_found_or_not():
    """`replans` and the list of their times (GET /mission's replan_ms) agree: a re-plan that finds
    no way counts and is timed too (the e2e run under load once saw 6 counted and 5 timed)."""
    route, log = route_and_log()
    route.ensure(HERE, 0.0, (10.0, 0.0), 0.0)
    # a wall right across the field: the route is blocked and no way is left
    route.set_drone_obstacles([np.array([[4.0, -20.0], [6.0, -20.0], [6.0, 20.0], [4.0, 20.0]])])
    assert not route.ensure(HERE, 0.0, (10.0, 0.0), 0.5)
    route.set_drone_obstacles([np.array([[4.0, -2.0], [6.0, -2.0], [6.0, 2.0], [4.0, 2.0]])])
    assert route.ensure(HERE, 0.0, (10.0, 0.0), 0.5 + PLAN_RETRY_S + 0.1)
    assert route.replans == len(route.replan_ms) == 1
    assert not [e for e in log.of(RoutePlanned) if e.event.replan]   # the found route was a retry, not a re-plan


def test_the_trajectory_waits_for_a_leader_held_up_and_runs_on_once_it_catches_up():
    """A stalled station leaves the robots halted (no heartbeat) while its clock jumps on; the
    moving reference must not run ahead of the leader, or the leader cuts the route's corners
    catching up (the e2e waypoints_ae run under load put a wing into the boulder that way)."""
    cfg = CFG.model_copy(update={"mission": CFG.mission.model_copy(update={"leader_reference": "trajectory"})})
    route = LeaderRoute(cfg, cfg.map.world_map(), EventLog(), stopwatch=lambda: 0.0)
    assert route.ensure(HERE, 0.0, (10.0, 0.0), 0.0) and route.trajectory is not None
    m = cfg.mission
    pose, _, _ = route.reference(1.0, 0.0, HERE)
    # the leader keeps up: the reference runs at the trajectory's own pace
    for t in np.arange(0.1, 3.01, 0.1):
        pose, v, _ = route.reference(1.0, t, Pose(pose.x, pose.y, 0.0))
    assert pose.x > 0.5 and v > 0
    # the leader halted where it is: the reference runs on until it is reference_stop_m ahead, and waits
    held = Pose(pose.x, 0.0, 0.0)
    for t in np.arange(3.1, 30.0, 0.1):
        pose, v, _ = route.reference(1.0, t, held)
    assert held.distance_to(pose.x, pose.y) <= m.reference_stop_m + 1e-9 and v < 1e-6
    # a jump of the station's clock does not move it on either
    pose, v, _ = route.reference(1.0, 60.0, held)
    assert held.distance_to(pose.x, pose.y) <= m.reference_stop_m + 1e-9
    # the leader at the reference again: it runs on at full pace
    pose, v, _ = route.reference(1.0, 60.1, Pose(pose.x, pose.y, 0.0))
    pose2, v2, _ = route.reference(1.0, 60.2, Pose(pose.x, pose.y, 0.0))
    assert v2 > 0 and pose2.x > pose.x
