import math

import numpy as np
import pytest

from sim_backends.models.lidar import cast_rays


def test_wall_in_front_gives_the_analytic_ranges():
    wall = np.array([[3.0, -10.0, 3.0, 10.0]])
    angles = np.array([0.0, math.pi / 4, -math.pi / 6, math.pi])
    r = cast_rays((0.0, 0.0), angles, 20.0, wall, np.empty((0, 3)))
    assert r[0] == pytest.approx(3.0)
    assert r[1] == pytest.approx(3.0 / math.cos(math.pi / 4))
    assert r[2] == pytest.approx(3.0 / math.cos(math.pi / 6))
    assert math.isinf(r[3])


def test_disc_and_range_limit():
    disc = np.array([[5.0, 0.0, 0.5]])
    r = cast_rays((0.0, 0.0), np.array([0.0, math.pi / 2]), 20.0, np.empty((0, 4)), disc)
    assert r[0] == pytest.approx(4.5) and math.isinf(r[1])
    assert math.isinf(cast_rays((0.0, 0.0), np.array([0.0]), 4.0, np.empty((0, 4)), disc)[0])


def test_nearest_hit_wins():
    segs = np.array([[2.0, -1.0, 2.0, 1.0], [4.0, -1.0, 4.0, 1.0]])
    disc = np.array([[3.0, 0.0, 0.2]])
    assert cast_rays((0.0, 0.0), np.array([0.0]), 10.0, segs, disc)[0] == pytest.approx(2.0)
