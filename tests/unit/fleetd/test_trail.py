"""Slots along the leader's trail (the formation's path frame): where a column and a wedge stand
on a bent path, the straight extension of a short trail, and the blend to rigid slots at a bend
too sharp for an offset."""
import math

import numpy as np
import pytest

from agents.geometry import Pose
import fleetd.formation.trail as trail_module
from fleetd.formation.trail import Trail


def _drive(trail: Trail, points):
    for p in points:
        trail.add(*p)


def _l_path(step=0.05):
    """East along y = 0 from x = 0 to 10, then a quarter circle of radius 5 to heading north."""
    east = [(x, 0.0) for x in np.arange(0.0, 10.0, step)]
    arc = [(10 + 5 * math.sin(a), 5 - 5 * math.cos(a)) for a in np.arange(0.0, math.pi / 2, step / 5)]
    north = [(15.0, 5 + y) for y in np.arange(0.0, 6.0, step)]
    return east + arc + north


def test_a_column_stands_on_the_path_the_leader_drove():
    trail = Trail(step_m=0.25)
    path = _l_path()
    _drive(trail, path)
    leader = Pose(15.0, 11.0, math.pi / 2)
    # 6 m back: on the north leg; 6 + 7.85 m back: at the start of the arc (its length is 5 * pi / 2)
    slots = trail.place(leader, {"a": (-6.0, 0.0), "b": (-6.0 - 5 * math.pi / 2 - 2.0, 0.0)})
    assert (slots["a"].x, slots["a"].y) == pytest.approx((15.0, 5.0), abs=0.05)
    assert slots["a"].yaw == pytest.approx(math.pi / 2, abs=0.1)
    assert (slots["b"].x, slots["b"].y) == pytest.approx((8.0, 0.0), abs=0.05)
    assert slots["b"].yaw == pytest.approx(0.0, abs=0.05)
    # the rigid frame would put it 14 m due south of the leader, far off the path
    assert math.dist((slots["b"].x, slots["b"].y), leader.compose(-6.0 - 5 * math.pi / 2 - 2.0, 0.0)) > 5


def test_wing_slots_keep_their_offset_from_the_path_through_a_gentle_bend():
    trail = Trail(step_m=0.25)
    _drive(trail, _l_path())
    leader = Pose(15.0, 11.0, math.pi / 2)
    back = 6.0 + 5 * math.pi / 4          # the middle of the arc, heading 45 degrees
    slots = trail.place(leader, {"left": (-back, 1.0), "right": (-back, -1.0)})
    centre = np.array([10 + 5 * math.sin(math.pi / 4), 5 - 5 * math.cos(math.pi / 4)])
    for key, dy in (("left", 1.0), ("right", -1.0)):
        s = slots[key]
        assert math.dist((s.x, s.y), centre) == pytest.approx(1.0, abs=0.05)
        assert s.yaw == pytest.approx(math.pi / 4, abs=0.05)
        assert s.curvature == pytest.approx(1 / 5, abs=0.03)    # |kappa * dy| = 0.2: no blending
    # the left wing is on the inside of the left turn: nearer the arc's centre (10, 5)
    assert math.dist((slots["left"].x, slots["left"].y), (10, 5)) == pytest.approx(4.0, abs=0.05)


def test_a_short_trail_extends_straight_and_a_reset_is_a_straight_line():
    trail = Trail()
    leader = Pose(2.0, 3.0, math.pi / 2)
    s = trail.place(leader, {"a": (-4.0, 1.0)})["a"]           # no trail: straight behind the leader
    assert (s.x, s.y) == pytest.approx(leader.compose(-4.0, 1.0), abs=1e-9)
    trail.reset_straight(Pose(0.0, 0.0, 0.0), 3.0)
    assert trail.points[0] == pytest.approx((-3.0, 0.0)) and trail.points[-1] == pytest.approx((0.0, 0.0))
    s = trail.place(Pose(0.0, 0.0, 0.0), {"a": (-10.0, -2.0)})["a"]   # past the trail's end: straight on
    assert (s.x, s.y) == pytest.approx((-10.0, -2.0), abs=1e-9)
    ahead = trail.place(Pose(0.0, 0.0, 1.0), {"a": (2.0, 0.0)})["a"]  # slots ahead are rigid
    assert (ahead.x, ahead.y) == pytest.approx(Pose(0.0, 0.0, 1.0).compose(2.0, 0.0))


def test_at_a_turn_on_the_spot_wing_slots_blend_to_the_rigid_ones(monkeypatch):
    trail = Trail(step_m=0.25)
    _drive(trail, [(x, 0.0) for x in np.arange(-10.0, 0.0, 0.05)])
    _drive(trail, [(0.0, y) for y in np.arange(0.0, 1.01, 0.05)])   # a 90 degree corner at the origin
    leader = Pose(0.0, 1.0, math.pi / 2)
    offsets = {"inner": (-1.0, 2.0), "outer": (-1.0, -2.0), "on": (-1.0, 0.0)}
    slots = trail.place(leader, offsets)
    for key in ("inner", "outer"):                                     # |kappa * dy| far above 0.7
        assert (slots[key].x, slots[key].y) == pytest.approx(leader.compose(*offsets[key]), abs=1e-6)
    assert (slots["on"].x, slots["on"].y) == pytest.approx((0.0, 0.0), abs=0.05)   # dy = 0 stays on the path
    # unblended, the inner wing would sit 2 m off a tangent swung half-way round the corner
    monkeypatch.setattr(trail_module, "FOLD_FROM", 50.0)
    monkeypatch.setattr(trail_module, "FOLD_TO", 60.0)
    folded = trail.place(leader, offsets)["inner"]
    assert math.dist((folded.x, folded.y), leader.compose(*offsets["inner"])) > 1.0


def test_the_tangent_is_not_swung_by_centimetre_noise():
    rng = np.random.default_rng(3)
    trail = Trail(step_m=0.25)
    _drive(trail, [(x + rng.normal(0, 0.03), rng.normal(0, 0.03)) for x in np.arange(0.0, 20.0, 0.05)])
    leader = Pose(20.0, 0.0, 0.0)
    slots = trail.place(leader, {f"s{k}": (-float(k), 4.0) for k in range(2, 15)})
    ys = [s.y for s in slots.values()]
    assert max(abs(y - 4.0) for y in ys) < 0.1      # 4 m out; a 0.1 m chord gives 0.2 m here
