"""A log-odds occupancy grid from 2D lidar scans, with the free space along each beam (S4's map).

Each cell holds the log-odds l = log(p / (1 - p)) that it is occupied, 0 (p = 0.5) while
unknown.  A scan taken at a pose (x, y, yaw: world ENU metres and radians) adds ``l_occupied``
to the cell of each return and ``l_free`` to every cell a beam crossed before its return (a
beam at the lidar's maximum range crosses free cells only), each cell once per scan, then
clamps to [``l_min``, ``l_max``].  So a cell clears when the lidar sees through it: a return
that was noise, or an obstacle that moved, disappears after a few scans (the clamp bounds how
many), instead of blocking the cells behind it for good.

Cells are those of a grid of ``res_m`` with its south-west corner at (x0_m, y0_m); row 0 is
the south edge.  Beams are walked in steps of half a cell, which visits every cell a beam
crosses except, at most, the corner of one it only clips.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fleetd.mapping.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


def returns_near(pose: tuple[float, float, float], angles_rad: np.ndarray, ranges_m: np.ndarray,
                 points_xy: list[tuple[float, float]], radius_m: float | list[float]) -> np.ndarray:
    """Which beams of a scan taken at ``pose`` returned within ``radius_m`` (one for all, or one per
    point) of one of ``points_xy`` (world m): the returns off the group's own robots, which are not
    obstacles."""
    r = np.asarray(ranges_m, float)
    near = np.zeros(len(r), bool)
    if not points_xy:
        return near
    radii = np.broadcast_to(np.asarray(radius_m, float), (len(points_xy),))
    ok = np.isfinite(r)
    a = pose[2] + np.asarray(angles_rad, float)
    px, py = pose[0] + np.where(ok, r, 0) * np.cos(a), pose[1] + np.where(ok, r, 0) * np.sin(a)
    for (x, y), rad in zip(points_xy, radii):
        near |= ok & (np.hypot(px - x, py - y) <= rad)
    return near


def robot_sized_near(pose: tuple[float, float, float], angles_rad: np.ndarray, ranges_m: np.ndarray,
                     points_xy: list[tuple[float, float]], search_m: float, size_m: float,
                     jump_m: float = 0.2) -> np.ndarray:
    """Which beams of a scan taken at ``pose`` returned off something robot-sized near one of
    ``points_xy`` (world m): a run of neighbouring returns (no range step over ``jump_m``) at
    most ``size_m`` from end to end, whose middle lies within ``search_m`` of a point.  A robot
    whose reported position is farther off than its 1-sigma says is still one of the group's,
    not an obstacle; a rock shows a longer face."""
    r = np.asarray(ranges_m, float)
    out = np.zeros(len(r), bool)
    if not points_xy or len(r) == 0:
        return out
    ok = np.isfinite(r)
    a = pose[2] + np.asarray(angles_rad, float)
    px, py = pose[0] + np.where(ok, r, 0) * np.cos(a), pose[1] + np.where(ok, r, 0) * np.sin(a)
    # runs of neighbouring returns: a new run at every gap or range step
    step = np.ones(len(r), bool)
    step[1:] = ~ok[1:] | ~ok[:-1] | (np.abs(np.diff(np.where(ok, r, 0))) > jump_m)
    run = np.cumsum(step)
    pts = np.asarray(points_xy, float)
    for k in np.unique(run[ok]):
        idx = np.flatnonzero((run == k) & ok)
        i, j = idx[0], idx[-1]
        if math.hypot(px[j] - px[i], py[j] - py[i]) > size_m:
            continue
        mx, my = px[idx].mean(), py[idx].mean()
        if (np.hypot(pts[:, 0] - mx, pts[:, 1] - my) <= search_m).any():
            out[idx] = True
    return out


def logit(p: float) -> float:
    return math.log(p / (1.0 - p))


@dataclass(frozen=True)
class LogOddsParams:
    """How much one return or one beam through a cell moves it, and where the map decides."""

    p_occupied: float = field(default=0.7, metadata={"gt": 0.5, "lt": 1})   # a return in the cell
    p_free: float = field(default=0.4, metadata={"gt": 0, "lt": 0.5})       # a beam through it
    p_min: float = field(default=0.12, metadata={"gt": 0, "lt": 0.5})       # clamps: how sure it can get,
    p_max: float = field(default=0.97, metadata={"gt": 0.5, "lt": 1})       # so a change is seen in a few scans
    occupied_above: float = field(default=0.65, metadata={"gt": 0.5, "lt": 1})
    free_below: float = field(default=0.35, metadata={"gt": 0, "lt": 0.5})

    def __post_init__(self) -> None:
        if not self.p_min < self.free_below < 0.5 < self.occupied_above < self.p_max:
            raise ValueError("need p_min < free_below < 0.5 < occupied_above < p_max")


class LogOddsGrid:
    def __init__(self, shape: tuple[int, int], res_m: float, x0_m: float, y0_m: float,
                 params: LogOddsParams = LogOddsParams()):
        self.shape, self.res_m, self.x0_m, self.y0_m = shape, res_m, x0_m, y0_m
        self.params = params
        self.l = np.zeros(shape, np.float32)
        self._l_occ, self._l_free = logit(params.p_occupied), logit(params.p_free)
        self._l_min, self._l_max = logit(params.p_min), logit(params.p_max)
        self.scans = 0

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row, col, inside) of world points ``xy`` (n x 2, m)."""
        col = np.floor((xy[:, 0] - self.x0_m) / self.res_m).astype(np.int64)
        row = np.floor((xy[:, 1] - self.y0_m) / self.res_m).astype(np.int64)
        inside = (row >= 0) & (row < self.shape[0]) & (col >= 0) & (col < self.shape[1])
        return row, col, inside

    def integrate(self, pose: tuple[float, float, float], angles_rad: np.ndarray, ranges_m: np.ndarray,
                  range_max_m: float, not_obstacle: np.ndarray | None = None) -> bool:
        """Add one scan taken at ``pose``: beam ``k`` points ``angles_rad[k]`` from the lidar's heading
        and measured ``ranges_m[k]`` (inf or >= ``range_max_m``: no return within range; NaN: no beam).
        A beam flagged in ``not_obstacle`` (it hit one of the group's robots) clears the cells up to
        its return but does not mark the return.  True when a cell crossed a threshold (occupied or free)."""
        x, y, yaw = pose
        a = np.asarray(angles_rad, float) + yaw
        r = np.asarray(ranges_m, float)
        ok = ~np.isnan(r)
        skip = np.zeros(len(r), bool) if not_obstacle is None else np.asarray(not_obstacle, bool)
        a, r, skip = a[ok], r[ok], skip[ok]
        ended = np.isfinite(r) & (r < range_max_m)
        hit = ended & ~skip
        length = np.where(ended, r, range_max_m)
        # Free space: points every half cell from the lidar up to (not into) the return's cell,
        # marked in a window around the lidar (each cell once per scan), returns marked after.
        step = self.res_m / 2.0
        n = np.ceil(length / step).astype(np.int64)
        beam = np.repeat(np.arange(len(r)), n)
        offset = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
        t = offset * step
        ca, sa = np.cos(a), np.sin(a)
        pts = np.column_stack([x + t * ca[beam], y + t * sa[beam]])
        ends = np.column_stack([x + r[hit] * ca[hit], y + r[hit] * sa[hit]])
        reach = float(length.max()) if len(length) else 0.0
        r0 = max(0, int(math.floor((y - reach - self.y0_m) / self.res_m)) - 1)
        c0 = max(0, int(math.floor((x - reach - self.x0_m) / self.res_m)) - 1)
        r1 = min(self.shape[0], int(math.floor((y + reach - self.y0_m) / self.res_m)) + 2)
        c1 = min(self.shape[1], int(math.floor((x + reach - self.x0_m) / self.res_m)) + 2)
        self.scans += 1
        if r1 <= r0 or c1 <= c0:
            return False
        win = self.l[r0:r1, c0:c1]
        free = np.zeros(win.shape, bool)
        occupied = np.zeros(win.shape, bool)
        fr, fc, fin = self.cells(pts)
        free[fr[fin] - r0, fc[fin] - c0] = True
        hr, hc, hin = self.cells(ends)
        occupied[hr[hin] - r0, hc[hin] - c0] = True
        free &= ~occupied
        occ_t, free_t = logit(self.params.occupied_above), logit(self.params.free_below)
        touched = free | occupied
        before = win[touched]
        win[free] += self._l_free
        win[occupied] += self._l_occ
        np.clip(win, self._l_min, self._l_max, out=win)
        after = win[touched]
        return bool(np.any((before > occ_t) != (after > occ_t)) or np.any((before < free_t) != (after < free_t)))

    def probability(self) -> np.ndarray:
        """p(occupied) of every cell (0.5 where unknown)."""
        return 1.0 / (1.0 + np.exp(-self.l))

    def occupied(self) -> np.ndarray:
        return self.l > logit(self.params.occupied_above)

    def free(self) -> np.ndarray:
        return self.l < logit(self.params.free_below)

    def unknown(self) -> np.ndarray:
        return ~(self.occupied() | self.free())

    def to_occupancy(self) -> OccupancyGrid:
        """The decided grid: occupied, free, or unknown where the evidence is neither (same cells)."""
        cells = np.full(self.shape, UNKNOWN, np.int8)
        cells[self.free()] = FREE
        cells[self.occupied()] = OCCUPIED
        return OccupancyGrid(self.res_m, self.x0_m, self.y0_m, cells)
