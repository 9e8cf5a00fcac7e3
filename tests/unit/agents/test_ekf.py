"""The EKF beside S11: consistent (its normalised estimation error within the chi-square
bounds on a simulated run whose noise matches its model), late fixes applied at their time,
gates, and the estimator choice in the agent's config."""
import math

import numpy as np
import pytest
from scipy.stats import chi2

from agents.geometry import Pose, wrap_angle
from agents.localisation.ekf import PoseEkf
from agents.localisation.fusion import FusionParams

P = FusionParams(estimator="ekf")


def simulate(rng, seconds=60.0, dt=0.04, gps_std=0.5, camera_std=0.1, camera_delay_s=0.6):
    """A unicycle driving a wavy path; odometry with exactly the model's random-walk noise, GPS at
    1 Hz, a camera fix (x, y, yaw) every 2 s that arrives ``camera_delay_s`` late.  Returns the
    NEES of the estimate at each GPS instant."""
    ekf = PoseEkf(Pose(0.0, 0.0, 0.0), P)
    truth = np.zeros(3)
    odom = np.zeros(3)
    ekf.on_odometry(*odom, 0.0)
    pending = []            # (due, stamp, truth then)
    nees = []
    t = 0.0
    for k in range(int(seconds / dt)):
        t = (k + 1) * dt
        v, w = 0.8, 0.4 * math.sin(0.2 * t)
        ds, dth = v * dt, w * dt
        truth = np.array([truth[0] + ds * math.cos(truth[2] + dth / 2), truth[1] + ds * math.sin(truth[2] + dth / 2),
                          wrap_angle(truth[2] + dth)])
        nds = ds + rng.normal(0, P.odom_dist_std_sqrt_m * math.sqrt(abs(ds)))
        ndth = dth + rng.normal(0, math.sqrt(P.odom_yaw_std_sqrt_rad ** 2 * abs(dth) + P.odom_yaw_std_sqrt_m ** 2 * abs(ds)))
        odom = np.array([odom[0] + nds * math.cos(odom[2] + ndth / 2), odom[1] + nds * math.sin(odom[2] + ndth / 2),
                         wrap_angle(odom[2] + ndth)])
        ekf.on_odometry(*odom, t)
        if k % 50 == 49:                                       # every 2 s a camera frame is taken
            pending.append((t + camera_delay_s, t, truth.copy()))
        for item in [p for p in pending if p[0] <= t]:
            _, stamp, then = item
            n = rng.normal(0, camera_std, 2)
            ekf.on_camera_fix(stamp, then[0] + n[0], then[1] + n[1], camera_std,
                              wrap_angle(then[2] + rng.normal(0, 0.02)), 0.02)
            pending.remove(item)
        if k % 25 == 24:
            n = rng.normal(0, gps_std, 2)
            ekf.on_position_fix(truth[0] + n[0], truth[1] + n[1], gps_std)
            e = ekf.x - truth
            e[2] = wrap_angle(e[2])
            nees.append(float(e @ np.linalg.solve(ekf.P, e)))
    return np.array(nees), ekf


def test_nees_is_within_its_chi_square_bounds():
    runs = 30
    nees = np.mean([simulate(np.random.default_rng(seed))[0] for seed in range(runs)], axis=0)
    lo, hi = chi2.ppf(0.025, 3 * runs) / runs, chi2.ppf(0.975, 3 * runs) / runs     # 95 % for the mean of 30
    inside = np.mean((nees >= lo) & (nees <= hi))
    assert inside >= 0.85, (inside, lo, hi, nees.mean())
    assert lo < nees.mean() < hi


def test_a_late_fix_corrects_the_present_as_the_past_it_saw():
    ekf = PoseEkf(Pose(0.0, 0.0, 0.0), P)
    ekf.on_odometry(0.0, 0.0, 0.0, 0.0)
    for k in range(1, 21):                                    # 2 m east in 2 s
        ekf.on_odometry(0.1 * k, 0.0, 0.0, 0.1 * k)
    # at t = 1 s the robot was seen 0.3 m north of where it believed (x = 1.0): all of it is shifted
    assert ekf.on_camera_fix(1.0, 1.0, 0.3, 0.01, 0.0, 0.01)
    assert ekf.estimate.pose.x == pytest.approx(2.0, abs=0.02)
    assert ekf.estimate.pose.y == pytest.approx(0.3, abs=0.02)
    assert ekf.camera_fixes == 1


def test_a_fix_far_outside_the_gate_is_refused():
    ekf = PoseEkf(Pose(0.0, 0.0, 0.0), P)
    ekf.on_odometry(0.0, 0.0, 0.0, 0.0)
    ekf.on_odometry(0.5, 0.0, 0.0, 0.5)
    before = ekf.estimate
    assert not ekf.on_slam_fix(0.5, 9.0, 4.0, 0.05, 0.0, 0.01)
    assert ekf.slam_refused == 1 and ekf.estimate == before


def test_a_filter_sure_of_a_wrong_pose_relocks_onto_its_gps():
    """A tight fix 5 m off (a drifting SLAM frame) taken while unsure makes the filter sure of a wrong
    place; GPS at the truth is refused ``gps_relock_after`` times, then taken; a late fix replayed
    over the relock keeps it."""
    cfg = FusionParams(estimator="ekf", gps_relock_after=5, initial_std_m=10.0)
    ekf = PoseEkf(Pose(0.0, 0.0, 0.0), cfg)
    ekf.on_odometry(0.0, 0.0, 0.0, 0.0)
    t = 0.1
    ekf.on_odometry(0.0, 0.0, 0.0, t)
    assert ekf.on_slam_fix(t, 0.0, 5.0, 0.05, 0.0, 0.01)
    assert ekf.estimate.pose.y > 4.9 and ekf.estimate.var_xy_m2 < 0.01
    for n in range(1, 6):
        t += 0.1
        ekf.on_odometry(0.0, 0.0, 0.0, t)
        ekf.on_position_fix(0.0, 0.0, 0.3)
        assert (ekf.gps_relocks == 1) == (n == 5)
    assert ekf.gps_refused == 4
    assert math.hypot(ekf.estimate.pose.x, ekf.estimate.pose.y) < 0.5
    ekf.on_odometry(0.0, 0.0, 0.0, t + 0.1)
    # a late fix from before the relock, of the wrong place it then believed: the relock is replayed over it
    assert ekf.on_camera_fix(t - 0.3, 0.0, 5.0, 0.3)
    assert math.hypot(ekf.estimate.pose.x, ekf.estimate.pose.y) < 0.5
    with pytest.raises(ValueError, match="gps_relock_after"):
        FusionParams(gps_relock_after=0)


def test_gps_makes_the_heading_observable():
    """Driving straight with a heading 0.2 rad off: GPS fixes alone turn the heading right (the
    cross terms of P), which S11 does only through its course-over-ground rule."""
    ekf = PoseEkf(Pose(0.0, 0.0, 0.2), FusionParams(estimator="ekf", initial_yaw_std_rad=0.3))
    ekf.on_odometry(0.0, 0.0, 0.0, 0.0)
    rng = np.random.default_rng(3)
    for k in range(1, 201):
        ekf.on_odometry(0.05 * k, 0.0, 0.0, 0.04 * k)        # the truth drives east
        if k % 25 == 0:
            n = rng.normal(0, 0.3, 2)
            ekf.on_position_fix(0.05 * k + n[0], n[1], 0.3)
    assert abs(ekf.estimate.pose.yaw) < 0.05


def test_the_agent_config_chooses_the_estimator():
    from agents.config import AgentConfig
    from agents.agent import Agent
    from agents.config.loading import ConfigError, parse_config

    base = {"robot_id": "r1", "role": "leader"}
    agent = Agent(parse_config({**base, "fusion": {"estimator": "ekf"}}, AgentConfig))
    assert isinstance(agent.fusion, PoseEkf)
    with pytest.raises(ConfigError, match="estimator 'kalman' is not one of inverse_variance, ekf"):
        parse_config({**base, "fusion": {"estimator": "kalman"}}, AgentConfig, source="agent.toml")


def test_the_prediction_written_out_is_the_jacobians_product():
    """`_predict` writes F P Fᵀ + G Q Gᵀ out element by element; here against the matrix form."""
    rng = np.random.default_rng(3)
    ekf = PoseEkf(Pose(0.0, 0.0, 0.0), P)
    cfg = ekf.cfg
    for _ in range(200):
        x = rng.normal(size=3) * [10, 10, 3]
        A = rng.normal(size=(3, 3))
        cov = A @ A.T + 1e-3 * np.eye(3)
        ds, dth = rng.normal() * 0.1, rng.normal() * 0.05
        h = x[2] + 0.5 * dth
        c, s = math.cos(h), math.sin(h)
        F = np.array([[1.0, 0.0, -ds * s], [0.0, 1.0, ds * c], [0.0, 0.0, 1.0]])
        G = np.array([[c, -0.5 * ds * s], [s, 0.5 * ds * c], [0.0, 1.0]])
        Q = np.diag([cfg.odom_dist_std_sqrt_m ** 2 * abs(ds),
                     cfg.odom_yaw_std_sqrt_rad ** 2 * abs(dth) + cfg.odom_yaw_std_sqrt_m ** 2 * abs(ds)])
        nx, nP = ekf._predict(x, cov, ds, dth)
        np.testing.assert_allclose(nP, F @ cov @ F.T + G @ Q @ G.T, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(nx[:2], [x[0] + ds * c, x[1] + ds * s], rtol=1e-12, atol=1e-12)
        assert nx[2] == pytest.approx(wrap_angle(x[2] + dth), abs=1e-12)
