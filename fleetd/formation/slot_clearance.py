"""Slots a follower can reach: a slot on or near an obstacle, or hidden from its follower behind
one, gives way to a clear place in the follower's sight on the way round to it.

A formation is rigid; the terrain is not.  Where a slot lands within the clearance of an
obstacle the station knows (the world map's, the drone map's, the lidar's), the follower cannot
reach it; where an obstacle stands between the follower and its slot, the follower's own DWA
stops it in front of the obstacle (a dynamic window sees a few metres of arcs, not the way
round).  Either way it lags, and the leader, waiting for it, stops too, for good.  So the
follower is sent instead to a way point: among the places within ``max_shift_m`` of it that are
clear (``clear``: cells within the slot clearance of an obstacle are not) and that it sees in a
straight line (``solid``: the obstacles grown by the robot's radius), the one with the shortest
way round the obstacles to the slot (grid distance through cells not ``solid``, then the
straight distance), which moves on as the follower does, until the slot itself is in sight.
The straight distance alone is not enough: a follower pressed against the middle of a rock's
face, its slot level with it beyond, is already as near its slot as any place it sees, and
would stay there for good.  Pure: boolean grids in, a point out.

Grids: (rows, cols), row 0 at ``y0_m``, cells ``res_m`` wide (world ENU metres); True = not
allowed.
"""
from __future__ import annotations

import math

import numpy as np

from fleetd.planning.grid_kernels import pad
from fleetd.planning.landmarks import dijkstra_kernel
from fleetd.planning.smoothing import in_sight

Cell = tuple[int, int]


def reachable_place(slot_xy: tuple[float, float], follower_xy: tuple[float, float], clear: np.ndarray,
                    solid: np.ndarray, res_m: float, x0_m: float, y0_m: float,
                    max_shift_m: float) -> tuple[float, float] | None:
    """The slot itself when its cell is clear and the follower sees it, else the centre of the
    cell within ``max_shift_m`` of the follower, clear and in its sight, with the shortest way
    round to the slot (cells no way reaches come last, by straight distance); None when there
    is none.  A slot outside the grid is returned as it is."""
    h, w = clear.shape

    def cell(p: tuple[float, float]) -> Cell:
        return int(math.floor((p[1] - y0_m) / res_m)), int(math.floor((p[0] - x0_m) / res_m))

    start, here = cell(slot_xy), cell(follower_xy)
    if not (0 <= start[0] < h and 0 <= start[1] < w and 0 <= here[0] < h and 0 <= here[1] < w):
        return slot_xy
    if solid[here]:
        solid = solid.copy()           # the follower already in an obstacle's margin: it may leave it
        solid[here] = False
    if not clear[start] and in_sight(solid, here, start):
        return slot_xy
    k = int(math.ceil(max_shift_m / res_m))
    r0, r1, c0, c1 = max(0, here[0] - k), min(h, here[0] + k + 1), max(0, here[1] - k), min(w, here[1] + k + 1)
    rows, cols = np.mgrid[r0:r1, c0:c1]
    ok = ~clear[r0:r1, c0:c1] & ((rows - here[0]) ** 2 + (cols - here[1]) ** 2 <= k * k)
    rows, cols = rows[ok], cols[ok]
    su, sv = (slot_xy[0] - x0_m) / res_m - 0.5, (slot_xy[1] - y0_m) / res_m - 0.5
    straight = np.hypot(rows - sv, cols - su)
    way = way_round(solid, start, here, 2 * k)[rows, cols]
    for i in np.lexsort((straight, way)):
        if in_sight(solid, here, (int(rows[i]), int(cols[i]))):
            return x0_m + (cols[i] + 0.5) * res_m, y0_m + (rows[i] + 0.5) * res_m
    return None


def way_round(solid: np.ndarray, slot: Cell, here: Cell, margin: int) -> np.ndarray:
    """Grid distance (cells, 8-connected, no corner cutting) from the slot's cell to every cell,
    searched in the box round the slot and the follower grown by ``margin`` cells; inf outside
    it and where no way reaches.  A slot in an obstacle starts from the nearest cell out of it."""
    h, w = solid.shape
    r0, r1 = max(0, min(slot[0], here[0]) - margin), min(h, max(slot[0], here[0]) + margin + 1)
    c0, c1 = max(0, min(slot[1], here[1]) - margin), min(w, max(slot[1], here[1]) + margin + 1)
    box = solid[r0:r1, c0:c1]
    out = np.full((h, w), np.inf)
    free_r, free_c = np.nonzero(~box)
    if len(free_r) == 0:
        return out
    sr, sc = slot[0] - r0, slot[1] - c0
    if box[sr, sc]:
        i = int(np.argmin((free_r - sr) ** 2 + (free_c - sc) ** 2))
        sr, sc = int(free_r[i]), int(free_c[i])
    out[r0:r1, c0:c1] = dijkstra_kernel(pad(box.astype(np.uint8)), sr, sc).reshape(box.shape)
    return out
