"""Choosing the formation from the room on each side of the route ahead, with hysteresis."""
import numpy as np
import pytest

from fleetd.formation.choice import FormationChooser, free_sides_along, free_width_along
from fleetd.formation.shapes import shape


def _corridor(gap_m: float, res: float = 0.1):
    """60 m x 40 m, a wall across x = 20..22 with a gap of ``gap_m`` centred on y = 0."""
    h, w = int(40 / res), int(60 / res)
    blocked = np.zeros((h, w), np.uint8)
    ys = -20 + (np.arange(h) + 0.5) * res
    xs = -10 + (np.arange(w) + 0.5) * res
    wall_cols = (xs >= 20) & (xs <= 22)
    wall_rows = np.abs(ys) > gap_m / 2
    blocked[np.ix_(wall_rows, wall_cols)] = 1
    return blocked, res, -10.0, -20.0


def test_free_width_is_the_gap_ahead_and_open_ground_elsewhere():
    blocked, res, x0, y0 = _corridor(3.0)
    route = [(0.0, 0.0), (40.0, 0.0)]
    assert free_width_along(blocked, res, x0, y0, route, ahead_m=10.0) == pytest.approx(30.0)   # open: 2 x max_m
    w = free_width_along(blocked, res, x0, y0, route, ahead_m=25.0)
    assert w == pytest.approx(3.0, abs=2 * res)
    # past the wall the room is back
    assert free_width_along(blocked, res, x0, y0, [(25.0, 0.0), (40.0, 0.0)], ahead_m=10.0) == pytest.approx(30.0)


def test_narrows_at_once_and_widens_only_with_room_to_spare():
    ch = FormationChooser(("wedge", "column"), robot_radius_m=0.3, margin_m=0.3, hysteresis_m=1.0)
    left, right = ch.needed_m("wedge", 4, 2.0)        # wedge of 4: arms of 2 (left) and 1 (right) slots 1.41 m apart
    assert (left, right) == pytest.approx((2 * 2 ** 0.5 + 0.6, 2 ** 0.5 + 0.6))
    # the same room each side, so the left arm decides; widening needs 0.5 m spare on each side
    rooms = [15, 15, left - 0.1, left - 0.1, left + 0.3, left + 0.45, left + 0.55, 15]
    picks = [ch.choose(r, r, 4, 2.0) for r in rooms]
    assert picks == ["wedge", "wedge", "column", "column", "column", "column", "wedge", "wedge"]


def test_each_side_must_have_room_for_its_arm():
    """16.5 m of free width is no room for a wedge whose left arm needs 3.4 m beside a wall 1.5 m away;
    the mirror image of the obstacle leaves room for the short right arm."""
    ch = FormationChooser(("wedge", "column"), robot_radius_m=0.3, margin_m=0.3, hysteresis_m=1.0)
    assert ch.choose(1.5, 15.0, 4, 2.0) == "column"
    ch = FormationChooser(("wedge", "column"), robot_radius_m=0.3, margin_m=0.3, hysteresis_m=1.0)
    assert ch.choose(15.0, 2.1, 4, 2.0) == "wedge"     # right arm: 1.41 + 0.6 m


def test_sides_measured_apart_beside_an_obstacle_on_one_side():
    res, h, w = 0.1, 400, 600
    blocked = np.zeros((h, w), np.uint8)
    ys = -20 + (np.arange(h) + 0.5) * res
    xs = -10 + (np.arange(w) + 0.5) * res
    blocked[np.ix_((ys >= 1.5) & (ys <= 6.0), (xs >= 10) & (xs <= 14))] = 1      # a rock 1.5 m left of y = 0
    route = [(0.0, 0.0), (30.0, 0.0)]
    left, right = free_sides_along(blocked, res, -10.0, -20.0, route, ahead_m=20.0)
    assert left == pytest.approx(1.5, abs=2 * res) and right == pytest.approx(15.0)
    assert free_width_along(blocked, res, -10.0, -20.0, route, ahead_m=20.0) == pytest.approx(16.5, abs=2 * res)
    # walked the other way, the rock is on the right
    back_l, back_r = free_sides_along(blocked, res, -10.0, -20.0, route[::-1], ahead_m=30.0)
    assert back_r == pytest.approx(1.5, abs=2 * res) and back_l == pytest.approx(15.0)


def test_extent_is_the_reach_of_the_slots_either_side():
    assert shape("column").extent_m(5, 2.0) == (0.0, 0.0)
    left, right = shape("line").extent_m(5, 2.0)
    assert left == pytest.approx(right) and left + right == pytest.approx(shape("line").width_m(5, 2.0))
    for name in ("wedge", "diamond", "grid", "circle"):
        left, right = shape(name).extent_m(6, 2.0)
        assert left + right == pytest.approx(shape(name).width_m(6, 2.0))


def test_nothing_fits_gives_the_narrowest_and_unknown_shapes_are_refused():
    ch = FormationChooser(("wedge", "line", "column"))
    assert ch.choose(0.25, 0.25, 4, 2.0) == "column"
    with pytest.raises(ValueError, match="unknown formation"):
        FormationChooser(("wedge", "blob"))


def _group_beside(rock):
    from fleetd.config import MissionConfig, PlanningConfig
    from fleetd.station.group_formation import GroupFormation
    from fleetd.mapping.world_map import Obstacle, Polygon, WorldMap

    world = WorldMap(-10, -20, 50, 20, (Obstacle("rock", Polygon(tuple(rock))),))
    mission = MissionConfig(formation="wedge", formation_auto=True, formation_preference=("wedge", "column"))
    return GroupFormation(mission, PlanningConfig(), world)


def test_the_group_takes_a_column_past_a_rock_on_its_long_side_and_keeps_the_wedge_on_its_short_side():
    """A wedge of 4 reaches 2.83 m left and 1.41 m right of the leader's line; a rock 2.5 m from the
    route leaves 17.5 m of free width, which the old width-only rule took for room enough."""
    from agents.geometry import Pose

    route = [(30.0, 0.0)]
    leader = Pose(0.0, 0.0, 0.0)
    left = _group_beside([(5, 2.5), (9, 2.5), (9, 6), (5, 6)])
    assert left.choose(leader, route, 4) == "column"
    assert left.free_sides_m[0] == pytest.approx(2.5, abs=0.2) and left.free_width_m > 15
    right = _group_beside([(5, -2.5), (9, -2.5), (9, -6), (5, -6)])
    assert right.choose(leader, route, 4) == "wedge"
    assert right.free_sides_m[1] == pytest.approx(2.5, abs=0.2)
