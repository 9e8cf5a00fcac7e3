"""The scan matcher finds a known pose: scans ray-cast in a synthetic room from a true pose, the
map built by the log-odds grid from other known poses, the guess off by up to the keyframe
spacing the issue names (~1 m, ~30°)."""
import math

import numpy as np
import pytest

from fleetd.slam.log_odds import LogOddsGrid
from fleetd.slam.scan_match import MatchParams, ScanMatcher, likelihood_field, scan_points
from sim_backends.models.lidar import cast_rays

ANGLES = np.linspace(-math.pi, math.pi, 360, endpoint=False)
RANGE_MAX = 12.0


def room_segments():
    """A 12 m x 8 m room with an L-shaped wall and two boxes (no symmetry to fool the match)."""
    segs = [(0, 0, 12, 0), (12, 0, 12, 8), (12, 8, 0, 8), (0, 8, 0, 0), (4, 0, 4, 3), (4, 3, 6, 3),
            (8, 5, 9, 5), (9, 5, 9, 6.5), (9, 6.5, 8, 6.5), (8, 6.5, 8, 5), (2, 6, 2.6, 6), (2.6, 6, 2.6, 6.6),
            (2.6, 6.6, 2, 6.6), (2, 6.6, 2, 6)]
    return np.array(segs, float)


def scan_at(pose, rng=None, noise_m=0.0):
    x, y, yaw = pose
    r = cast_rays((x, y), ANGLES + yaw, RANGE_MAX, room_segments(), np.zeros((0, 3)))
    if rng is not None:
        r = r + rng.normal(0.0, noise_m, r.shape)
    return r


def room_map():
    g = LogOddsGrid((180, 260), 0.05, -0.5, -0.5)
    for pose in ((2.0, 2.0, 0.3), (7.0, 2.0, 1.2), (10.0, 6.5, -2.0), (5.0, 6.0, 2.5), (1.0, 4.0, 0.0)):
        for _ in range(3):
            g.integrate(pose, ANGLES, scan_at(pose), RANGE_MAX)
    return g


@pytest.fixture(scope="module")
def matcher():
    g = room_map()
    return ScanMatcher(g.occupied(), g.res_m, g.x0_m, g.y0_m)


@pytest.mark.parametrize("truth,offset", [
    ((6.0, 4.5, 0.4), (0.3, -0.2, math.radians(8))),
    ((3.0, 4.0, -1.0), (-0.8, 0.6, math.radians(-25))),
    ((10.5, 2.0, 2.8), (0.5, 0.5, math.radians(20))),
])
def test_a_known_offset_is_found(matcher, truth, offset):
    rng = np.random.default_rng(7)
    r = scan_at(truth, rng, noise_m=0.02)
    guess = tuple(t + o for t, o in zip(truth, offset))
    m = matcher.match(ANGLES, r, RANGE_MAX, guess)
    assert m is not None and m.score > 0.6
    assert math.hypot(m.x - truth[0], m.y - truth[1]) < 0.05
    assert abs(math.remainder(m.yaw - truth[2], math.tau)) < math.radians(1.0)
    assert m.covariance.shape == (3, 3) and np.all(np.linalg.eigvalsh(m.covariance) >= -1e-12)


def test_the_right_pose_scores_higher_than_a_wrong_one(matcher):
    r = scan_at((6.0, 4.5, 0.4))
    pts = scan_points(ANGLES, r, RANGE_MAX, 180)
    s = matcher.scores(pts, np.array([6.0, 6.5]), np.array([4.5]), np.array([0.4]))
    assert s[0, 0, 0] > 0.9 and s[1, 0, 0] < s[0, 0, 0] - 0.3   # half a metre off: walls along x still fit


def test_too_few_returns_is_no_answer(matcher):
    r = np.full(len(ANGLES), np.inf)
    r[:5] = 2.0
    assert matcher.match(ANGLES, r, RANGE_MAX, (6.0, 4.5, 0.0)) is None


def test_the_likelihood_field_against_the_distance():
    occ = np.zeros((50, 50), bool)
    occ[25, 25] = True
    f = likelihood_field(occ, 0.1, 0.2)
    assert f[25, 25] == pytest.approx(1.0)
    assert f[25, 29] == pytest.approx(math.exp(-(0.4 ** 2) / (2 * 0.2 ** 2)), rel=0.02)   # 0.4 m away
    assert f[0, 0] < 1e-6


def test_params_bound_the_search():
    p = MatchParams(window_m=0.2, window_rad=math.radians(4))
    g = room_map()
    m = ScanMatcher(g.occupied(), g.res_m, g.x0_m, g.y0_m, p).match(ANGLES, scan_at((6.0, 4.5, 0.4)), RANGE_MAX,
                                                                     (6.8, 4.5, 0.4))
    assert m is not None and abs(m.x - 6.8) <= 0.2 + 0.1 + 1e-9    # the window (and one coarse step) bounds it
