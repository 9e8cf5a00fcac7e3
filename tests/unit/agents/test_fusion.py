import math

import numpy as np
import pytest

from agents.geometry import Pose
from agents.localisation.fusion import FusionParams, PoseFusion


def _drive(fusion: PoseFusion, rng, steps: int, ds: float, gps_std: float, truth0=(0.0, 0.0), yaw=0.0,
           odom_bias_yaw: float = 0.0):
    """Straight drive along ``yaw``; odometry has a heading bias, GPS is noisy; returns the true end point."""
    x, y = truth0
    ox = oy = oyaw = 0.0
    fusion.on_odometry(ox, oy, oyaw)
    for k in range(steps):
        x += ds * math.cos(yaw)
        y += ds * math.sin(yaw)
        oyaw += odom_bias_yaw
        ox += ds * math.cos(oyaw)
        oy += ds * math.sin(oyaw)
        fusion.on_odometry(ox, oy, oyaw)
        if k % 10 == 9:
            n = rng.normal(0.0, gps_std, size=2)
            fusion.on_position_fix(x + n[0], y + n[1], gps_std)
    return x, y


def test_dead_reckoning_alone_follows_odometry():
    f = PoseFusion(Pose(1.0, 2.0, math.pi / 2))
    f.on_odometry(0.0, 0.0, 0.0)
    f.on_odometry(1.0, 0.0, 0.0)   # 1 m forward in the odom frame
    p = f.estimate.pose
    assert (p.x, p.y) == pytest.approx((1.0, 3.0), abs=1e-9)
    assert f.estimate.var_xy_m2 > FusionParams().initial_std_m ** 2


@pytest.mark.parametrize("seed", range(3))
def test_gps_bounds_the_drift_of_odometry(seed):
    """A heading drift of 0.1 rad per 20 m (inside the noise model) against 0.3 m GPS."""
    rng = np.random.default_rng(seed)
    fused = PoseFusion(Pose(0.0, 0.0, 0.0), FusionParams(odom_yaw_std_sqrt_m=0.02))
    x, y = _drive(fused, rng, steps=2000, ds=0.02, gps_std=0.3, odom_bias_yaw=0.00005)
    # Odometry alone ends 40 m * sin(0.2 rad) / 2 ~ 4 m off here.
    odometry_alone_err = 40.0 * math.sin(0.2) / 2
    err = math.hypot(fused.estimate.pose.x - x, fused.estimate.pose.y - y)
    assert err < 0.5 < odometry_alone_err / 4
    # The reported variance is honest: the error is within 3 sigma.
    assert err < 3 * math.sqrt(fused.estimate.var_xy_m2)


def test_course_over_ground_corrects_a_wrong_initial_heading():
    rng = np.random.default_rng(2)
    f = PoseFusion(Pose(0.0, 0.0, 0.4), FusionParams(initial_yaw_std_rad=0.5))
    _drive(f, rng, steps=600, ds=0.02, gps_std=0.1, yaw=0.0)
    assert abs(f.estimate.pose.yaw) < 0.1


def test_camera_fix_enters_with_its_own_weight():
    f = PoseFusion(Pose(0.0, 0.0, 0.0), FusionParams(initial_std_m=10.0))
    f.on_position_fix(10.0, 0.0, std_m=1.0, camera=(0.0, 0.0, 0.1))
    # the camera (variance 0.01) dominates GPS (1.0) and the poor prior (100).
    assert f.estimate.pose.x == pytest.approx(10.0 * (1.0 / 1.0) / (1 / 100 + 1 / 1.0 + 1 / 0.01), rel=1e-6)


def _drive_timed(f: PoseFusion, seconds: float, v: float = 1.0, dt: float = 0.04):
    """Odometry of a straight drive along x at ``v``, stamped; returns the final stamp."""
    t = 0.0
    f.on_odometry(0.0, 0.0, 0.0, t)
    while t < seconds - 1e-9:
        t += dt
        f.on_odometry(v * t, 0.0, 0.0, t)
    return t


def test_a_late_camera_fix_is_compared_with_the_pose_it_saw():
    f = PoseFusion(Pose(0.0, 0.0, 0.0), FusionParams(initial_std_m=1.0))
    now = _drive_timed(f, 2.0)
    assert f.estimate.pose.x == pytest.approx(2.0, abs=1e-6)
    # The drone saw the robot at t=1 s at x = 1.5 (the estimate then said 1.0): the error is 0.5 m,
    # whatever the robot did since; with a fix far more precise than the estimate, most of it is taken.
    assert f.on_camera_fix(1.0, 1.5, 0.0, std_m=0.05)
    p = f.estimate.pose
    assert p.x == pytest.approx(2.5, abs=0.01) and p.y == pytest.approx(0.0, abs=1e-6)
    assert f.estimate.var_xy_m2 < 0.05 ** 2 * 1.01
    assert f.camera_fixes == 1 and now == pytest.approx(2.0)


def test_camera_heading_corrects_the_yaw():
    f = PoseFusion(Pose(0.0, 0.0, 0.0), FusionParams(initial_yaw_std_rad=0.2))
    _drive_timed(f, 1.0)
    assert f.on_camera_fix(0.5, 0.5, 0.0, std_m=0.05, yaw_rad=0.1, yaw_std_rad=0.01)
    assert f.estimate.pose.yaw == pytest.approx(0.1, abs=0.005)
    assert f.estimate.var_yaw_rad2 < 0.011 ** 2


def test_a_camera_fix_far_outside_the_gate_is_refused():
    f = PoseFusion(Pose(0.0, 0.0, 0.0))
    _drive_timed(f, 1.0)
    before = f.estimate
    assert not f.on_camera_fix(0.5, 12.0, 7.0, std_m=0.05)   # a misread marker
    assert f.estimate == before and f.camera_refused == 1
