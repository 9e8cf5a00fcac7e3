"""The tactical laws of S14: analytic values, and closed-loop properties on the unicycle."""
import math

import numpy as np
import pytest

from agents.control import MotionLimits, SlotReference, make_controller
from agents.geometry import Pose

LIM = MotionLimits(v_max_mps=0.8, omega_max_radps=2.0)


def _step(p: Pose, v: float, w: float, dt: float) -> Pose:
    return Pose(p.x + v * math.cos(p.yaw) * dt, p.y + v * math.sin(p.yaw) * dt, p.yaw + w * dt)


def test_reform_law_values():
    law = make_controller("tactical_reform", k_v=0.25, k_omega=1.0)
    assert law.compute(Pose(0, 0, 0), SlotReference(Pose(2, 0, 0)), LIM) == pytest.approx((0.5, 0.0))
    v, w = law.compute(Pose(0, 0, 0), SlotReference(Pose(0, 1, 0)), LIM)
    assert v == pytest.approx(0.25) and w == pytest.approx(math.pi / 2)
    assert law.compute(Pose(1, 1, 0), SlotReference(Pose(1.01, 1, 1.0)), LIM) == pytest.approx((0.0, 1.0))


def test_reform_law_brings_the_robot_to_its_slot_from_anywhere():
    law = make_controller("tactical_reform")
    rng = np.random.default_rng(1)
    for _ in range(50):
        p = Pose(*rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi))
        slot = Pose(*rng.uniform(-5, 5, 2), 0.0)
        for _ in range(3000):
            v, w = law.compute(p, SlotReference(slot), LIM)
            p = _step(p, v, w, 0.02)
        assert math.hypot(p.x - slot.x, p.y - slot.y) < 0.06


def test_keep_law_follows_the_group_velocity_and_holds_its_slot():
    law = make_controller("tactical_keep")
    # on its slot, facing the way the group goes: it drives at the group's speed
    v, w = law.compute(Pose(0, 0, 0), SlotReference(Pose(0, 0, 0), group_velocity=(0.5, 0.0)), LIM)
    assert v == pytest.approx(0.5) and w == pytest.approx(0.0)
    # closed loop: a slot moving east at 0.5 m/s, the robot 1 m behind and 0.5 m to the side
    p, t, dt = Pose(-1.0, 0.5, 0.3), 0.0, 0.02
    errs = []
    for _ in range(1500):
        slot = Pose(0.5 * t, 0.0, 0.0)
        v, w = law.compute(p, SlotReference(slot, group_velocity=(0.5, 0.0)), LIM)
        p = _step(p, v, w, dt)
        t += dt
        errs.append(math.hypot(p.x - 0.5 * t, p.y))
    assert errs[-1] < 0.05 and max(errs[-200:]) < 0.05


def test_keep_law_pushes_away_a_neighbour_closer_than_the_separation():
    law = make_controller("tactical_keep", separation_m=1.0)
    ref = SlotReference(Pose(0, 0, 0), group_velocity=(0.5, 0.0), neighbours=((0.5, 0.0),))   # 0.5 m ahead
    v, _ = law.compute(Pose(0, 0, 0), ref, LIM)
    assert v < 0.5                                   # it holds back
    far = SlotReference(Pose(0, 0, 0), group_velocity=(0.5, 0.0), neighbours=((1.5, 0.0),))
    assert law.compute(Pose(0, 0, 0), far, LIM)[0] == pytest.approx(0.5)


def test_reform_law_as_printed_drives_while_facing_away_and_face_first_turns_before():
    slot = SlotReference(Pose(-2.0, 0.0, 0.0))           # behind the robot
    printed = make_controller("tactical_reform", k_v=0.5)
    v, _ = printed.compute(Pose(0, 0, 0), slot, LIM)
    assert v == pytest.approx(0.8)                        # k_v * l = 1.0, clamped: it swings wide
    facing = make_controller("tactical_reform", k_v=0.5, face_first=1)
    v, w = facing.compute(Pose(0, 0, 0), slot, LIM)
    assert v == 0.0 and abs(w) > 0                        # cos(pi) < 0: turn on the spot first
    v, _ = facing.compute(Pose(0, 0, 0), SlotReference(Pose(1.0, 1.0, 0.0)), LIM)
    assert v == pytest.approx(0.5 * math.sqrt(2) * math.cos(math.pi / 4))
    with pytest.raises(ValueError, match="face_first must be 0 or 1"):
        make_controller("tactical_reform", face_first=0.5)


def test_only_the_keep_law_reads_neighbours():
    from agents.control import uses_neighbours

    assert uses_neighbours(make_controller("tactical_keep"))
    assert not any(uses_neighbours(make_controller(n)) for n in ("tactical_reform", "slot_pursuit", "kanayama"))
