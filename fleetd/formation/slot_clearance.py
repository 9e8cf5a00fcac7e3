"""Slots a follower can reach: a slot on or near an obstacle, or hidden from its follower behind
one, gives way to the nearest place to it that is clear and in the follower's sight.

A formation is rigid; the terrain is not.  Where a slot lands within the clearance of an
obstacle the station knows (the world map's, the drone map's, the lidar's), the follower cannot
reach it; where an obstacle stands between the follower and its slot, the follower's own DWA
stops it in front of the obstacle (a dynamic window sees a few metres of arcs, not the way
round).  Either way it lags, and the leader, waiting for it, stops too, for good.  So the
follower is sent instead to the place nearest its slot among those within ``max_shift_m`` of
it that are clear (``clear``: cells within the slot clearance of an obstacle are not) and that
it sees in a straight line (``solid``: the obstacles grown by the robot's radius): a way point
round the obstacle, which moves on as the follower does (and the slot with the leader), until
the slot itself is in sight.  Pure: boolean grids in, a point out.

Grids: (rows, cols), row 0 at ``y0_m``, cells ``res_m`` wide (world ENU metres); True = not
allowed.
"""
from __future__ import annotations

import math

import numpy as np

from fleetd.planning.smoothing import in_sight


def reachable_place(slot_xy: tuple[float, float], follower_xy: tuple[float, float], clear: np.ndarray,
                    solid: np.ndarray, res_m: float, x0_m: float, y0_m: float,
                    max_shift_m: float) -> tuple[float, float] | None:
    """The slot itself when its cell is clear and the follower sees it, else the centre of the cell
    nearest the slot among those within ``max_shift_m`` of the follower that are clear and in its
    sight; None when there is none.  A slot outside the grid is returned as it is."""
    h, w = clear.shape

    def cell(p: tuple[float, float]) -> tuple[int, int]:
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
    for i in np.argsort((rows - sv) ** 2 + (cols - su) ** 2, kind="stable"):
        if in_sight(solid, here, (int(rows[i]), int(cols[i]))):
            return x0_m + (cols[i] + 0.5) * res_m, y0_m + (rows[i] + 0.5) * res_m
    return None
