import math

import numpy as np
import pytest

from agents.control import MotionLimits, SlotReference, make_controller
from agents.geometry import Pose, wrap_angle

LIMITS = MotionLimits(v_max_mps=1.0, omega_max_radps=1.5)


def _simulate(ctrl, pose: Pose, ref_at, t_end: float, dt: float = 0.02) -> list[tuple[float, Pose]]:
    out = []
    t = 0.0
    while t < t_end:
        ref = ref_at(t)
        v, w = ctrl.compute(pose, ref, LIMITS)
        assert abs(v) <= LIMITS.v_max_mps + 1e-12 and abs(w) <= LIMITS.omega_max_radps + 1e-12
        pose = Pose(pose.x + v * dt * math.cos(pose.yaw), pose.y + v * dt * math.sin(pose.yaw),
                    wrap_angle(pose.yaw + w * dt))
        t += dt
        out.append((t, pose))
    return out


def test_unknown_controller_lists_the_known_ones():
    with pytest.raises(ValueError, match="slot_pursuit"):
        make_controller("nope")


@pytest.mark.parametrize("seed", range(5))
def test_reaches_a_still_slot_from_anywhere(seed):
    rng = np.random.default_rng(seed)
    start = Pose(*rng.uniform(-5, 5, size=2), rng.uniform(-math.pi, math.pi))
    slot = Pose(*rng.uniform(-5, 5, size=2), rng.uniform(-math.pi, math.pi))
    ctrl = make_controller("slot_pursuit")
    traj = _simulate(ctrl, start, lambda t: SlotReference(slot), 40.0)
    end = traj[-1][1]
    assert end.distance_to(slot.x, slot.y) < 0.1
    assert abs(wrap_angle(end.yaw - slot.yaw)) < 0.05


def test_tracks_a_moving_slot():
    v_ref = 0.5
    ctrl = make_controller("slot_pursuit")

    def ref_at(t):
        return SlotReference(Pose(v_ref * t, 2.0, 0.0), v_ref_mps=v_ref)

    traj = _simulate(ctrl, Pose(-1.0, 0.0, 0.5), ref_at, 30.0)
    t, end = traj[-1]
    assert end.distance_to(v_ref * t, 2.0) < 0.15
