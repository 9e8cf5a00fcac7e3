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
                  range_max_m: float) -> None:
        """Add one scan taken at ``pose``: beam ``k`` points ``angles_rad[k]`` from the lidar's heading
        and measured ``ranges_m[k]`` (inf or >= ``range_max_m``: no return within range; NaN: no beam)."""
        x, y, yaw = pose
        a = np.asarray(angles_rad, float) + yaw
        r = np.asarray(ranges_m, float)
        ok = ~np.isnan(r)
        a, r = a[ok], r[ok]
        hit = np.isfinite(r) & (r < range_max_m)
        length = np.where(hit, r, range_max_m)
        # Free space: points every half cell from the lidar up to (not into) the return's cell.
        step = self.res_m / 2.0
        n = np.ceil(length / step).astype(np.int64)
        beam = np.repeat(np.arange(len(r)), n)
        offset = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
        t = offset * step
        pts = np.column_stack([x + t * np.cos(a[beam]), y + t * np.sin(a[beam])])
        fr, fc, fin = self.cells(pts)
        ends = np.column_stack([x + r[hit] * np.cos(a[hit]), y + r[hit] * np.sin(a[hit])])
        hr, hc, hin = self.cells(ends)
        w = self.shape[1]
        occupied = np.unique(hr[hin] * w + hc[hin])
        free = np.setdiff1d(np.unique(fr[fin] * w + fc[fin]), occupied, assume_unique=True)
        flat = self.l.reshape(-1)
        flat[free] += self._l_free
        flat[occupied] += self._l_occ
        np.clip(flat, self._l_min, self._l_max, out=flat)
        self.scans += 1

    def probability(self) -> np.ndarray:
        """p(occupied) of every cell (0.5 where unknown)."""
        return 1.0 / (1.0 + np.exp(-self.l))

    def occupied(self) -> np.ndarray:
        return self.l > logit(self.params.occupied_above)

    def free(self) -> np.ndarray:
        return self.l < logit(self.params.free_below)

    def unknown(self) -> np.ndarray:
        return ~(self.occupied() | self.free())
