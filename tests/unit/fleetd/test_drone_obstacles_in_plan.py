"""The drone map's obstacles in planning: they block the grid, a route through them is
re-planned, a goal inside them is refused, and the layer follows the map as it is re-derived."""
import numpy as np
import pytest

from agents.wire.messages import RobotAutomatonState as RA
from agents.wire.messages import RobotRole
from fleetd.config import StationConfig
from fleetd.coordinator import CoordinatorState as CS
from fleetd.mapping.local_layer import LocalLayer
from fleetd.mapping.world_map import GoalRejected
from fleetd.planning.smoothing import in_sight
from fleetd.station import Station
from tests.unit.fleetd.test_station import state

BOX = np.array([[8.0, -3.0], [12.0, -3.0], [12.0, 3.0], [8.0, 3.0]])   # across the straight line to the goal


def _station(drone_obstacles: bool = True) -> Station:
    cfg = StationConfig.model_validate({
        "map": {"bounds_m": [-20, -20, 40, 20]}, "planner": "jump_point",
        "planning": {"drone_obstacles": drone_obstacles},
        "mission": {"spacing_m": 2.0, "leader_speed_mps": 0.5}})
    st = Station(cfg)
    st.on_presence("r1", True, 0.0)
    st.on_robot_state(state("r1", 0, 0, role=RobotRole.LEADER), 0.0)
    return st


def _moving(st: Station, t: float, x: float = 0.0) -> None:
    auto = RA.REFORMING if st.coordinator.state is CS.REFORM else RA.FORMATION
    st.on_robot_state(state("r1", x, 0, role=RobotRole.LEADER, automaton=auto, at_slot=True, t=t), t)
    st.step(t)


def _crosses_box(route, start=(0.0, 0.0)) -> bool:
    layer = LocalLayer((160, 240), 0.25, -20.0, -20.0, inflate_m=0.0)
    layer.set_drone_obstacles([BOX])
    cell = lambda p: (int((p[1] + 20) / 0.25), int((p[0] + 20) / 0.25))  # noqa: E731
    pts = [start] + list(route)
    return any(not in_sight(layer.drone, cell(a), cell(b)) for a, b in zip(pts[:-1], pts[1:]))


def test_layer_rasterises_replaces_and_versions_the_drone_obstacles():
    layer = LocalLayer((40, 40), 0.25, 0.0, 0.0, inflate_m=0.5)
    square = np.array([[4.0, 4.0], [6.0, 4.0], [6.0, 6.0], [4.0, 6.0]])
    n = layer.set_drone_obstacles([square])
    assert 64 <= n <= 81        # 2 m x 2 m of 0.25 m cells (8 x 8), cells on the edge counted in
    v = layer.version
    assert layer.set_drone_obstacles([square.copy()]) == 0 and layer.version == v   # same map: nothing new
    over = layer.overlay()
    assert over[int(5 / 0.25), int(5 / 0.25)] and over[int(5 / 0.25), int(3.6 / 0.25)]   # inflated by 0.5 m
    assert not over[int(5 / 0.25), int(3.2 / 0.25)]
    layer.set_drone_obstacles([square + 3.0])                # the map moved it: the old cells are free again
    assert layer.version > v and layer.drone_cells == n
    assert not layer.overlay()[int(5 / 0.25), int(5 / 0.25)]


def test_a_route_through_a_new_drone_obstacle_is_replanned_around_it():
    st = _station()
    st.set_goals([(20, 0)])
    st.start(0.0)
    st.step(0.1)
    assert st.coordinator.state is CS.REFORM
    _moving(st, 0.2)
    _moving(st, 0.3)
    assert st.coordinator.state is CS.KEEP_FORMATION and st.route.waypoints == [(20, 0)]   # open ground: straight
    st.on_drone_obstacles([BOX])
    _moving(st, 0.4, x=1.0)
    assert st.route.replans == 1 and st.route.plan_info.count == 2
    assert st.route.waypoints[-1] == (20, 0) and len(st.route.waypoints) > 1 and not _crosses_box(st.route.waypoints, (1.0, 0.0))
    # The next re-derived map has the same obstacle: no further re-plan.
    st.on_drone_obstacles([BOX.copy()])
    _moving(st, 0.5, x=1.2)
    assert st.route.replans == 1


def test_a_goal_inside_a_drone_obstacle_is_refused():
    st = _station()
    st.on_drone_obstacles([BOX])
    with pytest.raises(GoalRejected, match="within 0.6 m of an obstacle seen by the drone map"):
        st.set_goals([(10, 0)])
    with pytest.raises(GoalRejected, match="seen by the drone map"):
        st.set_goals([(7.6, 0)])     # outside the box, inside its inflation
    st.set_goals([(20, 0)])    # beyond it is fine: there is a way round


def test_drone_obstacles_can_be_left_out_of_planning():
    st = _station(drone_obstacles=False)
    st.on_drone_obstacles([BOX])
    st.set_goals([(10, 0)])
    assert st.route.layer.drone_cells == 0
