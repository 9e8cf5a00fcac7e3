"""The SLAM's smaller parts: ICP refinement, the CARMEN parser, the odometry noise model, the
scores (against evo, on trajectories whose errors are known), the matcher's ambiguity."""
import math

import numpy as np
import pytest

from fleetd.slam.carmen import beam_angles, parse_flaser
from fleetd.slam.evaluation import score
from fleetd.slam.icp import Reference
from fleetd.slam.odometry_noise import OdometryNoise, integrate, noisy_increments
from fleetd.slam.scan_match import ScanMatcher, scan_points
from fleetd.slam.se2 import compose, transform_points
from sim_backends.models.lidar import cast_rays

from . import ring_world


def ring_points(pose, rng):
    r = ring_world.scan(pose, rng, noise_m=0.005)
    return scan_points(ring_world.ANGLES, r, ring_world.RANGE_MAX - 0.1, 180)


@pytest.mark.parametrize("pose,offset", [((12.0, 2.5, 0.0), (0.08, -0.06, math.radians(2))),
                                         ((21.5, 9.0, 1.6), (-0.1, 0.1, math.radians(-3)))])
def test_icp_refines_a_nearby_guess_to_the_returns_precision(pose, offset):
    rng = np.random.default_rng(4)
    reference = np.concatenate([transform_points(p, ring_points(p, rng))
                                for p in (compose(pose, (-0.8, 0.1, 0.05)), compose(pose, (0.7, -0.1, -0.1)))])
    found = Reference(reference).align(ring_points(pose, rng), compose(pose, offset))
    assert found is not None
    assert math.hypot(found.pose[0] - pose[0], found.pose[1] - pose[1]) < 0.01
    assert abs(found.pose[2] - pose[2]) < math.radians(0.1)
    assert found.rms_m < 0.02


def test_icp_covariance_is_long_along_a_bare_corridor():
    walls = np.array([(-30, -1.5, 30, -1.5), (-30, 1.5, 30, 1.5)], float)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    r = cast_rays((0.0, 0.0), angles, 10.0, walls, np.zeros((0, 3)))
    pts = scan_points(angles, r + np.random.default_rng(5).normal(0, 0.005, r.shape), 10.0, 360)
    found = Reference(transform_points((0.0, 0.0, 0.0), pts)).align(pts, (0.02, 0.02, 0.0))
    assert found is not None
    assert found.covariance[0, 0] > 100 * found.covariance[1, 1]     # x (along) is free, y is not


def test_a_periodic_corridor_is_ambiguous_to_the_matcher():
    pillars = [seg for x in np.arange(-20.0, 21.0, 2.0)
               for seg in ring_world.box(x, 1.2, x + 0.3, 1.5)]
    walls = np.array([(-30, -1.5, 30, -1.5), (-30, 1.5, 30, 1.5)] + pillars, float)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    occupied = np.zeros((80, 1200), bool)             # 60 m x 4 m at 5 cm, from (-30, -2)
    for x in np.arange(-28.0, 28.0, 1.0):
        r = cast_rays((x, 0.0), angles, 10.0, walls, np.zeros((0, 3)))
        hit = np.isfinite(r)
        px, py = x + r[hit] * np.cos(angles[hit]), r[hit] * np.sin(angles[hit])
        occupied[((py + 2) / 0.05).astype(int).clip(0, 79), ((px + 30) / 0.05).astype(int).clip(0, 1199)] = True
    m = ScanMatcher(occupied, 0.05, -30.0, -2.0)
    r = cast_rays((0.1, 0.0), angles, 10.0, walls, np.zeros((0, 3)))
    found = m.match_points(scan_points(angles, r, 10.0, 180), (0.0, 0.0, 0.0), window=(2.5, math.radians(5)))
    assert found.runner_up > 0.9 * found.score        # a pillar 2 m on looks the same: ambiguous


def test_carmen_lines_parse_and_a_bad_one_is_named():
    line = "FLASER 4 1.0 2.0 3.0 4.0 0.5 0.6 0.1 0.5 0.7 0.2 12.5 host 13.25"
    scans = parse_flaser(["# comment", "ODOM 1 2 3 0 0 0 1 host 1", line], "log")
    assert len(scans) == 1
    s = scans[0]
    assert s.pose == (0.5, 0.6, 0.1) and s.odometry == (0.5, 0.7, 0.2) and s.timestamp_s == 13.25
    assert np.allclose(s.ranges_m, [1, 2, 3, 4])
    assert np.allclose(np.degrees(beam_angles(180))[[0, 1, 179]], [-90, -89, 89])
    assert np.allclose(np.degrees(beam_angles(181))[[0, 180]], [-90, 90])
    with pytest.raises(ValueError, match=r"log:2: malformed FLASER line: 14 fields for 4 ranges"):
        parse_flaser(["# ok", "FLASER 4 1 2 3 0.5 0.6 0.1 0.5 0.7 0.2 12.5 host 13.25"], "log")


def test_odometry_noise_is_seeded_and_vanishes_when_zero():
    ref = ring_world.drive()[:40]
    zero = integrate(ref[0], noisy_increments(ref, OdometryNoise(0, 0, 0, 0), np.random.default_rng(1)))
    assert np.allclose(zero, ref, atol=1e-9)
    a = noisy_increments(ref, OdometryNoise(), np.random.default_rng(7))
    b = noisy_increments(ref, OdometryNoise(), np.random.default_rng(7))
    c = noisy_increments(ref, OdometryNoise(), np.random.default_rng(8))
    assert a == b and a != c


def test_scores_see_known_errors():
    # an L: 30 steps of 1 m east, a quarter turn on the spot, 30 steps north
    ref = [(float(k), 0.0, 0.0) for k in range(31)] + [(30.0, float(k), math.pi / 2) for k in range(31)]
    stamps = [float(k) for k in range(len(ref))]
    same = score(ref, ref, stamps)
    assert same.ate_rmse_m < 1e-9 and same.rpe10_m < 1e-9
    moved = score(ref, [compose((3.0, -2.0, 0.7), p) for p in ref], stamps)   # a rigid motion: nothing wrong
    assert moved.ate_rmse_m < 1e-6 and moved.rpe1_m < 1e-6
    stretched = score(ref, [(1.1 * x, 1.1 * y, t) for x, y, t in ref], stamps)   # every step 10 cm too long
    assert stretched.rpe1_m == pytest.approx(0.1, abs=1e-6)
    assert stretched.rpe10_m == pytest.approx(1.0, abs=1e-6)
