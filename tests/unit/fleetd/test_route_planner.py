"""Grid route planners behind `GlobalPlanner`, and the station with one: routes round obstacles, goals
that cannot be reached are refused, a lost route holds the group."""
import math

import pytest

from fleetd.config import StationConfig
from fleetd.mapping.polygon import Polygon
from fleetd.mapping.world_map import GoalRejected, Obstacle, WorldMap
from fleetd.planning import NoPath, PlanningError, make_planner
from fleetd.planning.grid_search import Occupied
from fleetd.planning.smoothing import polyline_length

WALL = Obstacle("wall", Polygon(((9.0, -6.0), (11.0, -6.0), (11.0, 6.0), (9.0, 6.0))))
WORLD = WorldMap(-2.0, -10.0, 22.0, 10.0, (WALL,))


def _clear_of(world, route, start, margin):
    pts = [start] + route
    for a, b in zip(pts[:-1], pts[1:]):
        for k in range(101):
            x, y = a[0] + (b[0] - a[0]) * k / 100, a[1] + (b[1] - a[1]) * k / 100
            for ob in world.obstacles:
                assert ob.polygon.distance(x, y) >= margin, (x, y)


@pytest.mark.parametrize("name", ["astar", "jump_point"])
def test_route_goes_round_the_wall_and_ends_at_the_goal(name):
    planner = make_planner(name)
    route = planner.plan(WORLD, (0.0, 0.0), (20.0, 0.0))
    assert route[-1] == (20.0, 0.0) and len(route) >= 2
    _clear_of(WORLD, route, (0.0, 0.0), 0.35)
    length = polyline_length([(0.0, 0.0)] + route)
    # round either end of the 12 m wall with 0.6 m of inflation: about 2 * hypot(10, 6.6)
    assert 2 * math.hypot(10, 6.6) - 0.5 < length < 2 * math.hypot(10, 6.6) + 1.5


def test_the_two_grid_planners_agree_on_the_length():
    a = polyline_length([(0.0, 0.0)] + make_planner("astar").plan(WORLD, (0.0, 0.0), (20.0, 3.0)))
    j = polyline_length([(0.0, 0.0)] + make_planner("jump_point").plan(WORLD, (0.0, 0.0), (20.0, 3.0)))
    assert j == pytest.approx(a, rel=0.05)


@pytest.mark.parametrize("name", ["astar", "jump_point"])
def test_a_fresh_route_from_inside_an_inflation_is_not_blocked(name):
    """The leader stands within the inflation of the wall (0.6 m): the plan starts from the nearest
    free cell, and the route just planned must not count as blocked, or every re-plan would be
    (a re-plan storm: hundreds a minute, the group crawling)."""
    planner = make_planner(name)
    start = (8.6, 0.0)                                 # 0.4 m from the wall's west face
    route = planner.plan(WORLD, start, (20.0, 0.0))
    assert not planner.route_blocked(WORLD, start, route, None)
    assert planner.route_blocked(WORLD, (0.0, 0.0), [(20.0, 0.0)], None)    # straight through the wall


def test_goals_in_obstacles_or_enclosed_are_planning_errors():
    planner = make_planner("jump_point")
    with pytest.raises(Occupied, match="goal"):
        planner.plan(WORLD, (0.0, 0.0), (10.0, 0.0))
    box = WorldMap(-2.0, -10.0, 22.0, 10.0, (Obstacle("box", Polygon(((14.0, -3.0), (20.0, -3.0), (20.0, 3.0),
                                                                     (14.0, 3.0)))),
                                             Obstacle("hole", Polygon(((16.0, -1.0), (18.0, -1.0), (18.0, 1.0),
                                                                       (16.0, 1.0))))))
    ring = WorldMap(-2.0, -10.0, 22.0, 10.0, tuple(
        Obstacle(n, Polygon(p)) for n, p in (("s", ((12, -5), (20, -5), (20, -4), (12, -4))),
                                             ("n", ((12, 4), (20, 4), (20, 5), (12, 5))),
                                             ("w", ((12, -5), (13, -5), (13, 5), (12, 5))),
                                             ("e", ((19, -5), (20, -5), (20, 5), (19, 5))))))
    with pytest.raises(NoPath):
        planner.plan(ring, (0.0, 0.0), (16.0, 0.0))
    assert issubclass(NoPath, PlanningError) and box.obstacles


def _station(planner):
    from agents.wire.messages import Pose2D, RobotAutomatonState, RobotRole, RobotState
    from fleetd.station import Station

    cfg = StationConfig.model_validate({"planner": planner, "map": {
        "bounds_m": [-2, -10, 22, 10],
        "obstacles": [{"name": "wall", "polygon_m": [[9, -6], [11, -6], [11, 6], [9, 6]]},
                      {"name": "s", "polygon_m": [[14, -5], [20, -5], [20, -4], [14, -4]]},
                      {"name": "n", "polygon_m": [[14, 4], [20, 4], [20, 5], [14, 5]]},
                      {"name": "w", "polygon_m": [[14, -5], [15, -5], [15, 5], [14, 5]]},
                      {"name": "e", "polygon_m": [[19, -5], [20, -5], [20, 5], [19, 5]]}]}})
    st = Station(cfg, stopwatch=lambda: 0.0)
    st.on_presence("r1", True, 0.0)
    st.on_robot_state(RobotState(stamp_s=0.0, robot_id="r1", role=RobotRole.LEADER, pose=Pose2D(x_m=0, y_m=0, yaw_rad=0),
                                 v_mps=0, omega_radps=0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.01,
                                 automaton=RobotAutomatonState.STATIONARY), 0.0)
    return st


def test_station_refuses_unreachable_goals_with_a_grid_planner():
    st = _station("jump_point")
    st.set_goals([(20.0, 8.0)])                       # round the wall: fine
    with pytest.raises(GoalRejected, match="goal 1 .* unreachable from \\(20, 8\\)") as exc:
        st.set_goals([(20.0, 8.0), (17.0, 0.0)])      # inside the closed ring
    assert exc.value.index == 1
    with pytest.raises(GoalRejected, match="unreachable from the leader"):
        st.set_goals([(17.0, 0.0)])
    straight = _station("straight_line")
    straight.set_goals([(17.0, 0.0)])                 # the straight-line planner cannot tell


def _wait_built(planner, limit_s=120.0):
    import time

    t0 = time.monotonic()
    while planner.tables_built() is None:
        assert time.monotonic() - t0 < limit_s, "the background build did not finish"
        time.sleep(0.01)
    return planner.tables_built()


def test_background_tables_the_plain_search_serves_until_they_are_adopted():
    """Before adoption a plan is the plain search's (octile, scanning) node for node; after it, the
    same as a planner whose tables were made with the grid."""
    from fleetd.planning.grid_search import JumpPoint
    from fleetd.planning.route import GridRoutePlanner

    start, goal = (0.0, -8.0), (20.0, 3.0)
    made = make_planner("jump_point", landmarks=4)
    plain = GridRoutePlanner(JumpPoint())
    made.plan(WORLD, start, goal)
    plain.plan(WORLD, start, goal)
    assert made.last_expansions < plain.last_expansions    # the landmarks do guide it here

    from fleetd.runtime.table_thread import run_beside

    background = make_planner("jump_point", landmarks=4)
    background.background = run_beside
    background.plan(WORLD, start, goal)                      # starts the build; this plan does not wait
    assert not background.tables_ready
    assert background.last_expansions == plain.last_expansions
    build = _wait_built(background)
    assert build.error is None and build.seconds > 0
    background.plan(WORLD, start, goal)
    assert background.last_expansions == plain.last_expansions   # built, not adopted: still the plain search
    assert background.adopt_tables() is build and background.tables_ready
    assert background.tables_built() is None and background.adopt_tables() is None   # adopted once
    assert background.plan(WORLD, start, goal) == made.plan(WORLD, start, goal)
    assert background.last_expansions == made.last_expansions


def test_a_failed_background_build_leaves_the_plain_search(monkeypatch):
    from fleetd.planning.grid_search import PlanningGrid

    def broken(self):
        raise MemoryError("no room for the table")

    from fleetd.runtime.table_thread import run_beside

    monkeypatch.setattr(PlanningGrid, "jump_table", broken)
    planner = make_planner("jump_point", landmarks=2)
    planner.background = run_beside
    planner.grid(WORLD)
    build = _wait_built(planner)
    assert planner.adopt_tables() is build and "MemoryError: no room for the table" in build.error
    assert not planner.tables_ready and planner.tables_built() is None
    route = planner.plan(WORLD, (0.0, 0.0), (20.0, 0.0))     # the plain search, no table asked for
    assert route[-1] == (20.0, 0.0)


def test_a_station_s_background_tables_come_into_use_at_a_taped_input_and_replay_so():
    """The moment is an input: the replay adopts its own build there (waiting for it), so its plans
    before and after are the recorded ones."""
    from agents.wire.messages import Pose2D, RobotAutomatonState, RobotRole, RobotState
    from fleetd.runtime.table_thread import run_beside
    from fleetd.station import Station
    from fleetd.station.input_tape import TapedStation, apply_input

    cfg = StationConfig.model_validate({"planner": "jump_point", "planning": {"landmarks": 4}, "map": {
        "bounds_m": [-2, -10, 22, 10], "obstacles": [{"name": "wall", "polygon_m": [[9, -6], [11, -6], [11, 6], [9, 6]]}]}})
    tape = []
    st = TapedStation(cfg, lambda kind, now, args: tape.append((kind, now, args)), stopwatch=lambda: 0.0,
                      background_tables=run_beside)
    leader = RobotState(stamp_s=0.0, robot_id="r1", role=RobotRole.LEADER, pose=Pose2D(x_m=0, y_m=-8, yaw_rad=0),
                        v_mps=0, omega_radps=0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.01,
                        automaton=RobotAutomatonState.STATIONARY)
    st.on_presence("r1", True, 0.0)
    st.on_robot_state(leader, 0.0)
    st.set_goals([(20.0, 3.0)], now=0.0)            # checked by a plan: the plain search's
    assert not st.route.planner.tables_ready
    _wait_built(st.route.planner)
    assert st.route.tables_built()
    st.on_planning_tables(1.0)
    assert st.route.planner.tables_ready and not st.route.tables_built()
    st.set_goals([(20.0, 3.0), (0.0, 8.0)], now=1.5)
    ready = [e.event for e in st.events.after(0) if e.event.kind == "planning_tables"]
    assert len(ready) == 1 and ready[0].landmarks == 4 and ready[0].jump_table and ready[0].level == "info"
    assert ready[0].rows == 80 and ready[0].cols == 96 and "in use: 4 landmarks and the jump table" in ready[0].summary()
    assert [k for k, _, _ in tape].count("planning_tables") == 1

    fresh = Station(cfg, stopwatch=lambda: 0.0, background_tables=run_beside)
    for kind, now, args in tape:
        apply_input(fresh, kind, now, {} if kind == "planning_tables" else _taped(kind, args))
    assert fresh.route.planner.tables_ready
    strip = lambda s: [(e.seq, e.stamp_s, e.event.kind,  # noqa: E731
                        {k: v for k, v in e.event.data().items() if k not in ("planning_ms", "build_ms")})
                       for e in s.events.after(0)]
    assert strip(fresh) == strip(st)


def _taped(kind, args):
    import json

    from fleetd.station.input_tape import encode_input

    return json.loads(json.dumps(encode_input(kind, args)))
