"""Maps of the two Moving AI classes that ``../shared/data`` lacks, generated from a seed, with
problems whose optimal lengths come from an independent oracle.

* `rooms`: a square of ``rooms_per_side``² square rooms with 1-cell walls and one door (1 to
  ``room // 8`` cells wide, at a random place) in every wall between two rooms: the layout of
  Moving AI's ``room`` set (``64room_*`` are 512² maps of 64 rooms, 8 a side).
* `maze`: a perfect maze (one way between any two places; an iterative depth-first carve) of
  ``corridor``-cell corridors between 1-cell walls: the layout of Moving AI's ``maze512-4-*``.

They are like the benchmark's maps, not its files: the figures on them are ours, not
comparable with published figures on the originals.  `scenario` picks problems on a map (start
and goal cells, row-column) and their optimal lengths from SciPy's Dijkstra on the same movement
rules as the planners (8-connected, diagonal √2, no corner cutting), which shares no code with
them.  Blocked masks are uint8, 1 = blocked, row 0 first (as `fleetd.planning.movingai`).
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from fleetd.planning.movingai import Problem


def rooms(size: int = 512, rooms_per_side: int = 8, seed: int = 0) -> np.ndarray:
    """``rooms_per_side``² rooms in a ``size``² map; every wall between two rooms has one door."""
    rng = np.random.default_rng(seed)
    room = size // rooms_per_side
    if room < 3:
        raise ValueError(f"rooms of {room} cells (size {size}, {rooms_per_side} a side) leave no floor")
    blocked = np.zeros((size, size), np.uint8)
    for k in range(1, rooms_per_side):
        blocked[k * room, :] = 1
        blocked[:, k * room] = 1
    max_door = max(1, room // 8)
    for k in range(1, rooms_per_side):           # a wall line at k * room, split into segments by the rooms
        for j in range(rooms_per_side):
            lo, hi = j * room + 1, (j + 1) * room     # the segment's cells, between two crossings
            for line in (blocked[k * room, :], blocked[:, k * room]):
                width = int(rng.integers(1, max_door + 1))
                at = int(rng.integers(lo, max(lo + 1, hi - width + 1)))
                line[at:min(at + width, hi)] = 0
    return blocked


def maze(size: int = 512, corridor: int = 4, seed: int = 0) -> np.ndarray:
    """A perfect maze of ``corridor``-wide corridors between 1-cell walls in a ``size``² map (the
    cells past the last whole corridor are blocked)."""
    if corridor < 1:
        raise ValueError(f"corridor must be at least 1 cell, not {corridor}")
    rng = np.random.default_rng(seed)
    pitch = corridor + 1
    n = (size - 1) // pitch                      # corridor cells a side
    if n < 1:
        raise ValueError(f"a {size}² map has no room for a {corridor}-cell corridor")
    blocked = np.ones((size, size), np.uint8)

    def carve(r0: int, c0: int, r1: int, c1: int) -> None:
        blocked[1 + r0 * pitch:1 + r1 * pitch + corridor, 1 + c0 * pitch:1 + c1 * pitch + corridor] = 0

    seen = np.zeros((n, n), bool)
    seen[0, 0] = True
    carve(0, 0, 0, 0)
    stack = [(0, 0)]
    steps = ((0, 1), (1, 0), (0, -1), (-1, 0))
    while stack:
        r, c = stack[-1]
        options = [(r + dr, c + dc) for dr, dc in steps
                   if 0 <= r + dr < n and 0 <= c + dc < n and not seen[r + dr, c + dc]]
        if not options:
            stack.pop()
            continue
        nr, nc = options[int(rng.integers(len(options)))]
        seen[nr, nc] = True
        carve(min(r, nr), min(c, nc), max(r, nr), max(c, nc))
        stack.append((nr, nc))
    return blocked


def octile_graph(blocked: np.ndarray):
    """The free cells' movement graph as a SciPy sparse matrix (node = row * width + col):
    8-connected, straight steps 1 and diagonal √2, a diagonal only where both cells it passes
    between are free (no corner cutting)."""
    h, w = blocked.shape
    free = blocked == 0
    rows, cols, costs = [], [], []
    index = np.arange(h * w).reshape(h, w)
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        ok = free[r0:r1, c0:c1] & free[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        if dr and dc:
            ok &= free[r0 + dr:r1 + dr, c0:c1] & free[r0:r1, c0 + dc:c1 + dc]
        a = index[r0:r1, c0:c1][ok]
        b = index[r0 + dr:r1 + dr, c0 + dc:c1 + dc][ok]
        rows += [a, b]
        cols += [b, a]
        costs += [np.full(2 * a.size, np.sqrt(2.0) if dr and dc else 1.0)]
    n = h * w
    return coo_matrix((np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def scenario(blocked: np.ndarray, starts: int = 20, per_start: int = 10, seed: int = 0) -> list[Problem]:
    """``starts`` random free start cells, each with ``per_start`` goals spread over the distances
    it reaches (from near to the farthest, as the benchmark's buckets spread them); each problem's
    ``optimal`` is SciPy's Dijkstra distance, its ``bucket`` the goal's rank (0 nearest)."""
    rng = np.random.default_rng(seed)
    h, w = blocked.shape
    free = np.flatnonzero(blocked.ravel() == 0)
    if free.size < 2:
        raise ValueError("the map has fewer than two free cells")
    graph = octile_graph(blocked)
    chosen = rng.choice(free, size=min(starts, free.size), replace=False)
    dist = dijkstra(graph, directed=False, indices=chosen)
    out = []
    for s, d in zip(chosen, dist):
        reach = np.flatnonzero(np.isfinite(d) & (d > 0))
        if reach.size == 0:
            continue
        order = reach[np.argsort(d[reach], kind="stable")]
        picks = np.unique(np.linspace(0, order.size - 1, per_start).round().astype(int))
        for bucket, i in enumerate(picks):
            g = int(order[i])
            out.append(Problem(bucket, (int(s) // w, int(s) % w), (g // w, g % w), float(d[g])))
    return out
