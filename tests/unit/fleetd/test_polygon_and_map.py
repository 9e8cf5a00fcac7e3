import math

import numpy as np
import pytest

from fleetd.mapping.polygon import Polygon, point_segment_distance
from fleetd.mapping.world_map import GoalRejected, Obstacle, WorldMap

SQUARE = Polygon(((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)))


def test_contains_and_distance():
    assert SQUARE.contains(1.0, 1.0)
    assert SQUARE.contains(2.0, 1.0)          # boundary counts as inside
    assert not SQUARE.contains(3.0, 1.0)
    assert SQUARE.distance(3.0, 1.0) == pytest.approx(1.0)
    assert SQUARE.distance(3.0, 3.0) == pytest.approx(math.sqrt(2))
    assert SQUARE.distance(1.0, 1.0) == 0.0


def test_orientation_does_not_matter():
    cw = Polygon(tuple(reversed(SQUARE.vertices)))
    pts = np.random.default_rng(0).uniform(-1, 3, size=(200, 2))
    for x, y in pts:
        assert cw.contains(x, y) == SQUARE.contains(x, y)


def test_concave_polygon():
    u = Polygon(((0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)))
    assert not u.contains(1.5, 2.0)
    assert u.contains(0.5, 2.0) and u.contains(2.5, 2.0)


@pytest.mark.parametrize("verts", [((0, 0), (1, 1)), ((0, 0), (1, 1), (2, 2)), ((0, 0), (1, 0), (float("nan"), 1))])
def test_degenerate_polygons_are_refused(verts):
    with pytest.raises(ValueError):
        Polygon(verts)


def test_point_segment_distance():
    seg = np.array([[0.0, 0.0, 2.0, 0.0]])
    assert point_segment_distance(1.0, 1.0, seg)[0] == pytest.approx(1.0)
    assert point_segment_distance(3.0, 0.0, seg)[0] == pytest.approx(1.0)


def test_goal_checks_name_the_point_and_the_reason():
    world = WorldMap(-10, -10, 10, 10, (Obstacle("rock", SQUARE),))
    world.check_goal(0, 5.0, 5.0, 0.5)
    with pytest.raises(GoalRejected, match="outside the world") as err:
        world.check_goal(3, 11.0, 0.0, 0.5)
    assert err.value.index == 3 and err.value.point == (11.0, 0.0)
    with pytest.raises(GoalRejected, match="inside obstacle 'rock'"):
        world.check_goal(0, 1.0, 1.0, 0.5)
    with pytest.raises(GoalRejected, match="from obstacle 'rock'"):
        world.check_goal(0, 2.3, 1.0, 0.5)
