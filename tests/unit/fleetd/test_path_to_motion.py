"""From a grid path to motion: line-of-sight shortcuts and the time-parameterised trajectory."""
import math

import numpy as np
import pytest

from fleetd.planning.grid_search import JumpPoint, PlanningGrid
from fleetd.planning.smoothing import in_sight, polyline_length, shortcut, supercover
from fleetd.planning.trajectory import TrajectoryLimits, plan_trajectory


def test_supercover_touches_every_crossed_cell():
    assert supercover((0, 0), (0, 3)) == [(0, 0), (0, 1), (0, 2), (0, 3)]
    diag = supercover((0, 0), (2, 2))
    assert (0, 1) in diag and (1, 0) in diag and (2, 2) in diag       # corners count on both sides
    cells = supercover((0, 0), (1, 4))
    assert cells[0] == (0, 0) and cells[-1] == (1, 4) and len(cells) == 6
    for a, b in zip(cells[:-1], cells[1:]):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) <= 2


def _room():
    blocked = np.zeros((40, 60), np.uint8)
    blocked[0:30, 20:24] = 1        # a wall from the south, open at the north
    blocked[10:40, 40:43] = 1       # a wall from the north, open at the south
    return PlanningGrid.from_blocked(blocked, res_m=0.25)


def test_shortcut_is_shorter_and_stays_in_sight_of_free_cells():
    grid = _room()
    path = JumpPoint().search(grid, (5, 5), (35, 55))
    kept = shortcut(path.cells, grid.blocked)
    assert kept[0] == path.cells[0] and kept[-1] == path.cells[-1] and len(kept) < len(path.cells)
    for a, b in zip(kept[:-1], kept[1:]):
        assert in_sight(grid.blocked, a, b)
    assert polyline_length([(c, r) for r, c in kept]) <= path.length + 1e-9


def test_trajectory_respects_the_limits_and_stays_free():
    grid = _room()
    path = JumpPoint().search(grid, (5, 5), (35, 55))
    pts = [grid.centre_of(c) for c in shortcut(path.cells, grid.blocked)]
    lim = TrajectoryLimits(v_max_mps=0.6, omega_max_radps=1.0, a_max_mps2=0.5)
    clear = lambda a, b: in_sight(grid.blocked, grid.cell_of(*a), grid.cell_of(*b))  # noqa: E731
    tr = plan_trajectory(pts, lim, dt_s=0.05, clear=clear, initial_yaw=math.pi / 2)
    assert tr.v[0] == 0 and tr.v[-1] == pytest.approx(0.0, abs=1e-9)
    assert (tr.x[0], tr.y[0]) == pytest.approx(pts[0]) and (tr.x[-1], tr.y[-1]) == pytest.approx(pts[-1], abs=1e-6)
    assert np.all(np.abs(tr.v) <= lim.v_max_mps + 1e-9) and np.all(np.abs(tr.omega) <= lim.omega_max_radps + 1e-6)
    dt = np.diff(tr.t)
    assert np.all(dt > 0)
    assert np.all(np.abs(np.diff(tr.v)) / dt <= lim.a_max_mps2 * 1.05 + 1e-6)
    # moving forward along the heading, and the pose follows from integrating (v, omega)
    step = np.hypot(np.diff(tr.x), np.diff(tr.y))
    moving = step > 1e-4
    heading = np.arctan2(np.diff(tr.y), np.diff(tr.x))
    err = np.abs(np.vectorize(math.remainder)(heading - tr.yaw[:-1], math.tau))[moving]
    assert np.percentile(err, 99) < 0.1
    assert np.allclose(step, 0.5 * (tr.v[1:] + tr.v[:-1]) * dt, atol=2e-3)
    for x, y in zip(tr.x, tr.y):
        r, c = grid.cell_of(x, y)
        assert not grid.blocked[r, c], (x, y)
    assert tr.length_m <= polyline_length(pts) + 1e-6 and tr.duration_s > polyline_length(pts) / lim.v_max_mps
    x, y, yaw, v, w = tr.at(tr.duration_s / 2)
    assert 0 < v <= lim.v_max_mps


def test_sharp_reversal_turns_on_the_spot():
    tr = plan_trajectory([(0.0, 0.0), (2.0, 0.0), (0.0, 0.0)], TrajectoryLimits(max_fillet_turn_rad=math.radians(120)))
    spot = (tr.v == 0) & (np.abs(tr.omega) > 0)
    assert spot.any()
    turned = tr.yaw[spot]
    assert abs(math.remainder(tr.yaw[-1] - math.pi, math.tau)) < 1e-6 and len(turned) > 3
    with pytest.raises(ValueError):
        plan_trajectory([(1.0, 1.0), (1.0, 1.0)])


def test_a_re_plan_while_moving_keeps_the_speed():
    tr = plan_trajectory([(0.0, 0.0), (3.0, 1.0), (6.0, 0.0)], TrajectoryLimits(v_max_mps=0.6), initial_yaw=0.5,
                         v_start=0.5)
    assert tr.v[0] == pytest.approx(0.5) and tr.v[1] > 0.4
    assert not ((tr.v == 0) & (np.abs(tr.omega) > 0)).any()      # no stop to turn on the spot
    rest = plan_trajectory([(0.0, 0.0), (3.0, 1.0)], TrajectoryLimits(), initial_yaw=math.pi / 2)
    assert ((rest.v == 0) & (np.abs(rest.omega) > 0)).any()        # from rest it turns first
