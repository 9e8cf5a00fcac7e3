"""The differential heuristic's table (ALT's landmarks on the grid, `grid_kernels._heuristic` reads it).

`dijkstra_kernel` gives every cell's distance from a source under the movement rules of
`fleetd.planning.grid_kernels` (8-connected, no corner cutting); `landmarks` places ``k``
landmarks by farthest points and keeps their distances exactly, as straight and diagonal steps,
a cell's k side by side.  Also used for the cells a follower can reach
(`fleetd.formation.slot_clearance`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from fleetd.planning.grid_kernels import SQRT2, _can_step


@njit(cache=True)
def _bucket_push(bucket, size, node):
    if size == bucket.shape[0]:
        bigger = np.empty(2 * size, np.int64)
        bigger[:size] = bucket
        bucket = bigger
    bucket[size] = node
    return bucket, size + 1


@njit(cache=True, nogil=True)
def _dijkstra(blocked, sr, sc, steps):
    """Distances (cells) from (sr, sc) to every cell under the same movement rules; inf where
    unreachable.  With ``steps`` (cells x 2, else 0 x 2) also each cell's straight and diagonal
    steps along the shortest path found: its distance exactly, as a + b sqrt(2).

    Dial's buckets of width 1 (the shortest step) in place of a heap: a cell settled from
    bucket i reaches its neighbours at i + 1 or later, so the cells of one bucket cannot shorten
    each other and come out in any order, each final (three buckets in a ring, as a step is at
    most sqrt(2) < 2)."""
    h, w = blocked.shape[0] - 2, blocked.shape[1] - 2
    counting = steps.shape[0] > 0
    dist = np.full(h * w, math.inf)
    done = np.zeros(h * w, np.bool_)
    ring = [np.empty(1024, np.int64) for _ in range(3)]
    sizes = np.zeros(3, np.int64)
    dist[sr * w + sc] = 0.0
    ring[0], sizes[0] = _bucket_push(ring[0], 0, sr * w + sc)
    i, pending = 0, 1
    while pending > 0:
        b = i % 3
        j = 0
        while j < sizes[b]:           # the bucket grows while it is read: nothing lands in it, but be safe
            node = ring[b][j]
            j += 1
            pending -= 1
            if done[node]:
                continue
            done[node] = True
            d = dist[node]
            r, c = node // w, node % w
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if dr == 0 and dc == 0:
                        continue
                    if not _can_step(blocked, r, c, dr, dc):
                        continue
                    nb = (r + dr) * w + c + dc
                    diagonal = dr != 0 and dc != 0
                    nd = d + (SQRT2 if diagonal else 1.0)
                    if nd < dist[nb]:
                        dist[nb] = nd
                        if counting:
                            steps[nb, 0] = steps[node, 0] + (0 if diagonal else 1)
                            steps[nb, 1] = steps[node, 1] + (1 if diagonal else 0)
                        t = int(nd) % 3
                        ring[t], sizes[t] = _bucket_push(ring[t], sizes[t], nb)
                        pending += 1
        sizes[b] = 0
        i += 1
    return dist


@njit(cache=True, nogil=True)
def dijkstra_kernel(blocked, sr, sc):
    """Distances (cells) from (sr, sc) to every cell (see `_dijkstra`); inf where unreachable."""
    return _dijkstra(blocked, sr, sc, np.zeros((0, 2), np.int64))


def landmarks(blocked_padded: np.ndarray, k: int) -> np.ndarray:
    """``k`` landmarks' distances for the differential heuristic, as each cell's straight and
    diagonal steps from the landmark (cells x k x 2: a cell's k pairs side by side, one cache line
    a heuristic evaluation at 16 landmarks; a distance is exactly a + b sqrt(2)).  Placed by farthest
    points: each new landmark is the reachable cell farthest from those already chosen, starting
    from the cell farthest from the middle free cell (in raster order).  Fewer columns when fewer
    cells are reachable; (cells x 0 x 2) when ``k`` is 0 or the grid has no free cell.

    uint16, 4 bytes a landmark a cell (uint32, 8 bytes, when twice the middle cell's eccentricity,
    a bound on every landmark's distance, reaches 65535 steps).  A cell the landmark cannot reach
    (another component) keeps the type's largest value in both: between two such cells the
    landmark gives 0, and between cells of two components any value is admissible, as no path
    joins them (the moves are symmetric).  The pairs are the
    float64 distances without their rounding: the heuristic, its ties and the expansions are the
    same as with float64 distances (8 bytes a landmark a cell); counting the steps made the
    building no slower on random512-40-5 and 1.6x slower on Boston_0_256 (docs/planning.md).

    Fixed point in place of float64 was tried and measured (bench.run --only planning,
    2026-12-24), kept exactly consistent by reading q = floor(d / s) as q s / (1 + 2 s): 16-bit
    steps (s ~ 0.015 cells on random512-40-5) took its median query from 1.1 to 3.1 ms, and even
    32-bit steps (s = 2^-16, a heuristic weaker by 3e-5) from 1.1 to 1.6 ms, median expansions
    1670 -> 2786: on a map whose heuristic is exact along the optimal paths, f ties there, and a
    heuristic weaker in proportion to its value (any rounding that stays consistent) turns the
    tie-break toward the shallow nodes."""
    h, w = blocked_padded.shape[0] - 2, blocked_padded.shape[1] - 2
    free = np.flatnonzero(blocked_padded[1:-1, 1:-1].ravel() == 0)
    if k <= 0 or len(free) == 0:
        return np.empty((h * w, 0, 2), np.uint16)
    start = int(free[len(free) // 2])
    d0 = dijkstra_kernel(blocked_padded, start // w, start % w)
    # no landmark is further from a cell than twice the middle cell's eccentricity
    far = 2.0 * float(d0[np.isfinite(d0)].max())
    dtype = np.uint16 if far < np.iinfo(np.uint16).max - 1 else np.uint32
    table = np.empty((h * w, k, 2), dtype)
    nearest = np.where(np.isfinite(d0), d0, -1.0)   # distance to the nearest landmark so far
    n = 0
    for _ in range(k):
        cell = int(np.argmax(nearest))
        if nearest[cell] <= 0:
            break
        # contiguous while the Dijkstra writes it (the table's strided column was 1.45x slower);
        # the type's largest value where the landmark does not reach
        steps = np.full((h * w, 2), np.iinfo(dtype).max, dtype)
        steps[cell] = 0
        d = _dijkstra(blocked_padded, cell // w, cell % w, steps)
        table[:, n, :] = steps
        n += 1
        nearest = np.minimum(nearest, np.where(np.isfinite(d), d, np.inf))
    return table if n == k else np.ascontiguousarray(table[:, :n, :])
