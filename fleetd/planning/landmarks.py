"""The differential heuristic's table (ALT's landmarks on the grid, `grid_kernels._heuristic` reads it).

`dijkstra_kernel` gives every cell's distance from a source under the movement rules of
`fleetd.planning.grid_kernels` (8-connected, no corner cutting); `landmarks` places ``k``
landmarks by farthest points and keeps their distances, a cell's k side by side.  Also used
for the cells a follower can reach (`fleetd.formation.slot_clearance`).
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
def dijkstra_kernel(blocked, sr, sc):
    """Distances (cells) from (sr, sc) to every cell under the same movement rules; inf where
    unreachable.  Dial's buckets of width 1 (the shortest step) in place of a heap: a cell
    settled from bucket i reaches its neighbours at i + 1 or later, so the cells of one bucket
    cannot shorten each other and come out in any order, each final (three buckets in a ring,
    as a step is at most sqrt(2) < 2)."""
    h, w = blocked.shape[0] - 2, blocked.shape[1] - 2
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
                    nd = d + (SQRT2 if dr != 0 and dc != 0 else 1.0)
                    if nd < dist[nb]:
                        dist[nb] = nd
                        t = int(nd) % 3
                        ring[t], sizes[t] = _bucket_push(ring[t], sizes[t], nb)
                        pending += 1
        sizes[b] = 0
        i += 1
    return dist


def landmarks(blocked_padded: np.ndarray, k: int) -> np.ndarray:
    """``k`` landmarks' distances (cells x k: a cell's k distances side by side, one or two cache
    lines a heuristic evaluation) for the differential heuristic, placed by farthest points: each
    new landmark is the reachable cell farthest from those already chosen, starting from the cell
    farthest from the middle free cell (in raster order).  Fewer columns when fewer cells are
    reachable; (cells x 0) when ``k`` is 0 or the grid has no free cell.

    float64, 8 bytes a landmark a cell.  Fixed point was tried and measured (bench.run --only
    planning, 2026-12-24), kept exactly consistent by reading q = floor(d / s) as q s / (1 + 2 s):
    16-bit steps (s ~ 0.015 cells on random512-40-5) took its median query from 1.1 to 3.1 ms,
    and even 32-bit steps (s = 2^-16, a heuristic weaker by 3e-5) from 1.1 to 1.6 ms, median
    expansions 1670 -> 2786: on a map whose heuristic is exact along the optimal paths, f ties
    there, and a heuristic weaker in proportion to its value (any consistent rounding) turns the
    tie-break toward the shallow nodes."""
    h, w = blocked_padded.shape[0] - 2, blocked_padded.shape[1] - 2
    free = np.flatnonzero(blocked_padded[1:-1, 1:-1].ravel() == 0)
    out = np.empty((h * w, 0))
    if k <= 0 or len(free) == 0:
        return out
    start = int(free[len(free) // 2])
    d0 = dijkstra_kernel(blocked_padded, start // w, start % w)
    nearest = np.where(np.isfinite(d0), d0, -1.0)   # distance to the nearest landmark so far
    rows = []
    for _ in range(k):
        cell = int(np.argmax(nearest))
        if nearest[cell] <= 0:
            break
        d = dijkstra_kernel(blocked_padded, cell // w, cell % w)
        rows.append(d)
        nearest = np.minimum(nearest, np.where(np.isfinite(d), d, np.inf))
    return np.ascontiguousarray(np.array(rows).T) if rows else out
