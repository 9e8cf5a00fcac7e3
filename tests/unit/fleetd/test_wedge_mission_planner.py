import itertools
import math

import pytest

from fleetd.formation.wedge import wedge_offsets
from fleetd.mapping.world_map import WorldMap
from fleetd.planning import make_planner


def test_wedge_shape():
    offs = wedge_offsets(3, 2.0)
    s = 2.0 / math.sqrt(2)
    assert [c for o in offs for c in o] == pytest.approx([-s, s, -s, -s, -2 * s, 2 * s])
    assert wedge_offsets(0, 2.0) == []


@pytest.mark.parametrize("n", [1, 3, 6, 11])
def test_wedge_slots_keep_the_spacing(n):
    pts = [(0.0, 0.0)] + wedge_offsets(n, 1.5)
    for a, b in itertools.combinations(pts, 2):
        assert math.dist(a, b) >= 1.5 - 1e-9
    assert all(x < 0 for x, _ in pts[1:])   # everyone behind the leader


def test_planner_registry():
    p = make_planner("straight_line")
    assert p.plan(WorldMap(0, 0, 10, 10), (1, 1), (5, 5)) == [(5, 5)]
    with pytest.raises(ValueError, match="straight_line"):
        make_planner("a_star_deluxe")
