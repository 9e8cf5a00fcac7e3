import itertools
import math

import pytest

from fleetd.formation.wedge import wedge_offsets
from fleetd.mapping.world_map import WorldMap
from fleetd.station.mission import Mission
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


def test_mission_queue():
    m = Mission()
    m.set_goals([(1, 1), (2, 2)])
    assert m.current == (1, 1) and m.remaining == 2 and not m.on_last_goal
    m.advance(3.0)
    assert m.current == (2, 2) and m.on_last_goal
    m.append_goals([(3, 3)])
    assert not m.on_last_goal and m.remaining == 2
    m.advance(4.0)
    m.advance(5.0)
    assert m.current is None and m.reached == [3.0, 4.0, 5.0]


def test_planner_registry():
    p = make_planner("straight_line")
    assert p.plan(WorldMap(0, 0, 10, 10), (1, 1), (5, 5)) == [(5, 5)]
    with pytest.raises(ValueError, match="straight_line"):
        make_planner("a_star_deluxe")
