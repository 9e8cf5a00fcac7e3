"""The log-odds grid: returns mark cells, beams clear the cells they cross, the clamp bounds how
long a wrong cell stays, analytic geometry of a wall seen from a known pose."""
import math

import numpy as np
import pytest

from fleetd.slam.log_odds import LogOddsGrid, LogOddsParams, logit

RES = 0.1


def grid():
    return LogOddsGrid((100, 100), RES, 0.0, 0.0)   # 10 m x 10 m, south-west corner at the origin


def cell(x, y):
    return int(y / RES), int(x / RES)


def wall_scan(dist_m, n=181, fov=math.radians(60)):
    """Ranges of ``n`` beams over ``fov`` to a wall ``dist_m`` ahead (perpendicular to the heading)."""
    a = np.linspace(-fov / 2, fov / 2, n)
    return a, dist_m / np.cos(a)


def test_a_wall_ahead_is_occupied_the_way_to_it_free_and_behind_it_unknown():
    g = grid()
    a, r = wall_scan(4.0)
    for _ in range(3):
        g.integrate((1.0, 5.0, 0.0), a, r, range_max_m=8.0)
    occ, free, unknown = g.occupied(), g.free(), g.unknown()
    assert occ[cell(5.05, 5.0)] and occ[cell(5.05, 6.0)]             # the wall at x = 5
    assert all(free[cell(x, 5.0)] for x in np.arange(1.05, 4.9, 0.1))  # the way to it
    assert unknown[cell(6.0, 5.0)] and unknown[cell(1.0, 1.0)]       # behind it, and outside the beams
    ys = np.nonzero(occ[:, int(5.05 / RES)])[0] * RES
    half = 4.0 * math.tan(math.radians(30))                          # the wall's seen half-width
    assert ys.min() == pytest.approx(5.0 - half, abs=0.15) and ys.max() == pytest.approx(5.0 + half, abs=0.15)


def test_a_false_return_clears_once_the_lidar_sees_through_it():
    g = grid()
    spot = (3.05, 5.05)
    for _ in range(20):                     # a phantom return, seen many times
        g.integrate((1.0, 5.0, 0.0), np.array([0.0]), np.array([2.05]), range_max_m=8.0)
    assert g.occupied()[cell(*spot)]
    a, r = wall_scan(4.0)                   # now the beams pass through it to the real wall
    scans = 0
    while g.occupied()[cell(*spot)]:
        g.integrate((1.0, 5.0, 0.0), a, r, range_max_m=8.0)
        scans += 1
        assert scans < 20, "the clamp must bound how long a wrong cell stays"
    p = g.params
    bound = math.ceil((logit(p.p_max) - logit(p.occupied_above)) / -logit(p.p_free)) + 1
    assert scans <= bound
    for _ in range(10):
        g.integrate((1.0, 5.0, 0.0), a, r, range_max_m=8.0)
    assert g.free()[cell(*spot)] and g.l[cell(*spot)] == pytest.approx(logit(p.p_min))


def test_max_range_beams_clear_but_mark_nothing_and_beams_leaving_the_grid_are_cut():
    g = grid()
    a = np.linspace(-0.3, 0.3, 31)
    for _ in range(2):                     # one beam through a cell is not yet enough to call it free
        g.integrate((5.0, 5.0, math.pi / 2), a, np.full(31, np.inf), range_max_m=20.0)   # north, past the edge
    assert not g.occupied().any()
    assert g.free()[cell(5.0, 9.9)] and g.free()[cell(5.0, 5.5)]
    g.integrate((5.0, 5.0, 0.0), np.array([0.0, 0.1]), np.array([np.nan, 30.0]), range_max_m=40.0)
    assert not g.occupied().any()          # a return outside the grid is dropped, not wrapped


def test_each_cell_once_per_scan_and_the_probability():
    g = grid()
    a = np.linspace(-0.05, 0.05, 50)       # 50 beams over the same few cells
    g.integrate((1.0, 5.0, 0.0), a, np.full(50, 2.05), range_max_m=8.0)
    near = g.l[cell(1.55, 5.0)]
    assert near == pytest.approx(logit(g.params.p_free))            # crossed by all 50 beams: one update
    assert g.probability()[cell(3.05, 5.0)] == pytest.approx(g.params.p_occupied, abs=1e-6)
    assert g.probability()[cell(8.0, 8.0)] == 0.5 and g.scans == 1


def test_params_are_checked():
    with pytest.raises(ValueError):
        LogOddsParams(free_below=0.1, p_min=0.2)
