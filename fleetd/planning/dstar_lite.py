"""Incremental re-planning on the grid: D* Lite (Koenig & Likhachev, AAAI 2002), compiled with numba.

D* Lite searches backwards, from the goal toward the robot, and keeps its search: when cells
become blocked (or free) it repairs only the part of the search those cells affect, and when
the robot moves it only shifts the priorities (``km``).  A re-plan after a small change near
the route then costs a fraction of a fresh search, and the path stays optimal.

Same movement rules as `fleetd.planning.grid_kernels` (8-connected, straight 1, diagonal
sqrt(2), no corner cutting), uniform cost.  The state lives in numpy arrays held by
`DStarLite`; the kernels below are pure functions of those arrays.  Priorities are the pair
(min(g, rhs) + h + km, min(g, rhs)) compared lexicographically; the open list is a binary
heap with lazy deletion: an entry counts only while it equals the cell's current key
(``qk1``/``qk2``) and the cell is marked open.

Costs are integers (a straight step is ``UNIT`` = 2**32, a diagonal ``DIAG`` = round(sqrt(2) *
UNIT)): D* Lite decides ties between keys, and float sums of sqrt(2) taken in different orders
differ in the last bit, which hid an open cell behind its twin and ended a repair early.  The
rounding of sqrt(2) is 1e-10 relative, far below the smallest difference between two path
lengths on grids of this size.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from fleetd.planning.grid_kernels import _can_step, _free, pad

UNIT = 1 << 32
DIAG = int(round(math.sqrt(2.0) * UNIT))
INF = 1 << 62          # unreachable; INF plus any step or key still fits in int64


@njit(cache=True, inline="always")
def _octile(r0, c0, r1, c1):
    dr, dc = abs(r1 - r0), abs(c1 - c0)
    return UNIT * max(dr, dc) + (DIAG - UNIT) * min(dr, dc)


@njit(cache=True, inline="always")
def _step_cost(blocked, r, c, rr, cc):
    """Cost of the step (r, c) -> (rr, cc) between 8-neighbours, INF where it is not allowed."""
    if not (_free(blocked, r, c) and _can_step(blocked, r, c, rr - r, cc - c)):
        return INF
    return DIAG if r != rr and c != cc else UNIT


@njit(cache=True, inline="always")
def _less(a1, a2, b1, b2):
    return a1 < b1 or (a1 == b1 and a2 < b2)


@njit(cache=True)
def _hpush(k1, k2, vals, n, a, b, val):
    if n == k1.shape[0]:
        n1, n2, nv = np.empty(2 * n, np.int64), np.empty(2 * n, np.int64), np.empty(2 * n, np.int64)
        n1[:n], n2[:n], nv[:n] = k1, k2, vals
        k1, k2, vals = n1, n2, nv
    i = n
    k1[i], k2[i], vals[i] = a, b, val
    while i > 0:
        p = (i - 1) // 2
        if not _less(k1[i], k2[i], k1[p], k2[p]):
            break
        k1[p], k1[i] = k1[i], k1[p]
        k2[p], k2[i] = k2[i], k2[p]
        vals[p], vals[i] = vals[i], vals[p]
        i = p
    return k1, k2, vals, n + 1


@njit(cache=True)
def _hpop(k1, k2, vals, n):
    n -= 1
    k1[0], k2[0], vals[0] = k1[n], k2[n], vals[n]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= n:
            break
        m = left
        if left + 1 < n and _less(k1[left + 1], k2[left + 1], k1[left], k2[left]):
            m = left + 1
        if not _less(k1[m], k2[m], k1[i], k2[i]):
            break
        k1[m], k1[i] = k1[i], k1[m]
        k2[m], k2[i] = k2[i], k2[m]
        vals[m], vals[i] = vals[i], vals[m]
        i = m
    return n


@njit(cache=True)
def _drop_stale(k1, k2, vals, n, qk1, qk2, open_):
    """Pop entries off the top until the top one is current (or the heap is empty)."""
    while n > 0:
        u = vals[0]
        if open_[u] and qk1[u] == k1[0] and qk2[u] == k2[0]:
            break
        n = _hpop(k1, k2, vals, n)
    return n


@njit(cache=True)
def _best_successor(blocked, w, u, g):
    """(min over u's successors s of c(u, s) + g(s), that s); (INF, -1) when none is reachable."""
    r, c = u // w, u % w
    best, arg = INF, -1
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            step = _step_cost(blocked, r, c, r + dr, c + dc)
            if step < INF:
                v = step + g[(r + dr) * w + c + dc]
                if v < best:
                    best, arg = v, (r + dr) * w + c + dc
    return best, arg


@njit(cache=True)
def _best_rhs(blocked, w, u, g):
    return _best_successor(blocked, w, u, g)[0]


@njit(cache=True)
def _requeue(w, u, sr, sc, km, g, rhs, qk1, qk2, open_, k1, k2, vals, n):
    """Open ``u`` with its current key if it is locally inconsistent, else close it."""
    open_[u] = False
    if g[u] != rhs[u]:
        m = min(g[u], rhs[u])
        a, b = m + _octile(u // w, u % w, sr, sc) + km, m
        qk1[u], qk2[u], open_[u] = a, b, True
        k1, k2, vals, n = _hpush(k1, k2, vals, n, a, b, u)
    return k1, k2, vals, n


@njit(cache=True)
def _update_vertex(blocked, w, u, goal, sr, sc, km, g, rhs, qk1, qk2, open_, k1, k2, vals, n):
    if u != goal:
        rhs[u] = _best_rhs(blocked, w, u, g)
    return _requeue(w, u, sr, sc, km, g, rhs, qk1, qk2, open_, k1, k2, vals, n)


@njit(cache=True)
def _update_around(blocked, w, h, u, goal, sr, sc, km, g, rhs, qk1, qk2, open_, k1, k2, vals, n):
    """Update ``u``'s in-bounds 8-neighbours (its predecessors)."""
    r, c = u // w, u % w
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            rr, cc = r + dr, c + dc
            if 0 <= rr < h and 0 <= cc < w:
                k1, k2, vals, n = _update_vertex(blocked, w, rr * w + cc, goal, sr, sc, km, g, rhs, qk1, qk2,
                                                 open_, k1, k2, vals, n)
    return k1, k2, vals, n


@njit(cache=True)
def compute_shortest_path(blocked, start, goal, km, g, rhs, qk1, qk2, open_, k1, k2, vals, n, max_expansions):
    """Expand until the start's g is settled (the optimised loop of the paper's Fig. 4: a
    neighbour's rhs is recomputed only when the expanded cell was its best successor).
    Returns (heap arrays, n, expansions, done)."""
    h, w = blocked.shape[0] - 2, blocked.shape[1] - 2
    sr, sc = start // w, start % w
    expansions = 0
    while True:
        n = _drop_stale(k1, k2, vals, n, qk1, qk2, open_)
        ms = min(g[start], rhs[start])
        s1, s2 = ms + km, ms                      # the start's key (its heuristic to itself is 0)
        if n == 0 or not _less(k1[0], k2[0], s1, s2):
            if rhs[start] == g[start] or n == 0:
                return k1, k2, vals, n, expansions, True
        if max_expansions > 0 and expansions >= max_expansions:
            return k1, k2, vals, n, expansions, False
        u = vals[0]
        old1, old2 = k1[0], k2[0]
        n = _hpop(k1, k2, vals, n)
        open_[u] = False
        r, c = u // w, u % w
        m = min(g[u], rhs[u])
        new1, new2 = m + _octile(r, c, sr, sc) + km, m
        expansions += 1
        if _less(old1, old2, new1, new2):
            qk1[u], qk2[u], open_[u] = new1, new2, True
            k1, k2, vals, n = _hpush(k1, k2, vals, n, new1, new2, u)
            continue
        over = g[u] > rhs[u]
        g_old = g[u]
        g[u] = rhs[u] if over else INF
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                step = _step_cost(blocked, rr, cc, r, c)
                if step >= INF:
                    continue
                s = rr * w + cc
                if s == goal:
                    continue
                if over:
                    if step + g[u] < rhs[s]:
                        rhs[s] = step + g[u]
                        k1, k2, vals, n = _requeue(w, s, sr, sc, km, g, rhs, qk1, qk2, open_, k1, k2, vals, n)
                elif rhs[s] == step + g_old:
                    rhs[s] = _best_rhs(blocked, w, s, g)
                    k1, k2, vals, n = _requeue(w, s, sr, sc, km, g, rhs, qk1, qk2, open_, k1, k2, vals, n)
        if not over:
            k1, k2, vals, n = _update_vertex(blocked, w, u, goal, sr, sc, km, g, rhs, qk1, qk2, open_,
                                             k1, k2, vals, n)


@njit(cache=True)
def apply_changes(blocked, cells, values, start, goal, km, g, rhs, qk1, qk2, open_, k1, k2, vals, n):
    """Set ``blocked`` at flat ``cells`` to ``values`` and update every vertex whose edges changed."""
    h, w = blocked.shape[0] - 2, blocked.shape[1] - 2
    sr, sc = start // w, start % w
    for i in range(cells.shape[0]):
        u = cells[i]
        blocked[u // w + 1, u % w + 1] = values[i]
    for i in range(cells.shape[0]):
        u = cells[i]
        # Every edge that a cell's state changes has an end in its 8-neighbourhood (the
        # no-corner-cutting rule included): re-evaluate the cell and its neighbours.
        k1, k2, vals, n = _update_vertex(blocked, w, u, goal, sr, sc, km, g, rhs, qk1, qk2, open_, k1, k2, vals, n)
        k1, k2, vals, n = _update_around(blocked, w, h, u, goal, sr, sc, km, g, rhs, qk1, qk2, open_,
                                         k1, k2, vals, n)
    return k1, k2, vals, n


@njit(cache=True)
def extract_path(blocked, start, goal, g):
    """Cells (flat) from start to goal, each step to the neighbour minimising step + g; empty if none."""
    h, w = blocked.shape[0] - 2, blocked.shape[1] - 2
    out = np.empty(h * w, np.int64)
    if g[start] >= INF:
        return out[:0]
    u, k = start, 0
    out[0] = u
    while u != goal and k < h * w - 1:
        nxt = _best_successor(blocked, w, u, g)[1]
        if nxt < 0:
            return out[:0]
        u = nxt
        k += 1
        out[k] = u
    return out[:k + 1]


class DStarLite:
    """One goal's incremental search over a grid.  ``blocked``: (rows, cols), 1 = blocked.

    `plan` from a start gives the optimal cells to the goal; `update` applies changed cells
    and `plan` after it repairs the search instead of starting over.  Not thread-safe."""

    def __init__(self, blocked: np.ndarray, goal: tuple[int, int]):
        self.shape = blocked.shape
        self.blocked = pad(np.asarray(blocked, np.uint8))
        h, w = self.shape
        cells = h * w
        self.goal = goal[0] * w + goal[1]
        self.g = np.full(cells, INF, np.int64)
        self.rhs = np.full(cells, INF, np.int64)
        self.qk1, self.qk2 = np.zeros(cells, np.int64), np.zeros(cells, np.int64)
        self.open = np.zeros(cells, np.bool_)
        self.k1, self.k2, self.vals = (np.empty(1024, np.int64) for _ in range(3))
        self.n = 0
        self.km = 0
        self.start: int | None = None
        self.expansions = 0          # of the last `plan`
        self.rhs[self.goal] = 0
        self._open_goal = True       # the goal is pushed once the first start is known (its key needs it)

    def _flat(self, cell: tuple[int, int]) -> int:
        return cell[0] * self.shape[1] + cell[1]

    def cell_blocked(self, cell: tuple[int, int]) -> bool:
        return bool(self.blocked[cell[0] + 1, cell[1] + 1])

    def update(self, blocked: np.ndarray) -> int:
        """Bring the grid to ``blocked``; returns the number of cells that changed."""
        inner = self.blocked[1:-1, 1:-1]
        changed = np.flatnonzero(inner != blocked)
        if len(changed) and self.start is not None:
            values = np.asarray(blocked, np.uint8).ravel()[changed]
            self.k1, self.k2, self.vals, self.n = apply_changes(
                self.blocked, changed.astype(np.int64), values, self.start, self.goal, self.km, self.g, self.rhs,
                self.qk1, self.qk2, self.open, self.k1, self.k2, self.vals, self.n)
        elif len(changed):
            inner[...] = blocked
        return len(changed)

    def move_to(self, start: tuple[int, int]) -> None:
        """The robot is now at ``start``: shift the priorities (km) for the next repair."""
        s = self._flat(start)
        w = self.shape[1]
        if self.start is None:
            self.start = s
        elif s != self.start:
            self.km += _octile(self.start // w, self.start % w, s // w, s % w)
            self.start = s

    def plan(self, start: tuple[int, int], max_expansions: int = 0) -> list[tuple[int, int]] | None:
        """The optimal cells from ``start`` to the goal, or None when there is none (or the search
        stopped at ``max_expansions``)."""
        s = self._flat(start)
        w = self.shape[1]
        self.move_to(start)
        if self._open_goal:
            gr, gc = divmod(self.goal, w)
            a = _octile(gr, gc, s // w, s % w) + self.km
            self.qk1[self.goal], self.qk2[self.goal], self.open[self.goal] = a, 0, True
            self.k1, self.k2, self.vals, self.n = _hpush(self.k1, self.k2, self.vals, self.n, a, 0, self.goal)
            self._open_goal = False
        self.k1, self.k2, self.vals, self.n, self.expansions, done = compute_shortest_path(
            self.blocked, s, self.goal, self.km, self.g, self.rhs, self.qk1, self.qk2, self.open,
            self.k1, self.k2, self.vals, self.n, max_expansions)
        if not done:
            return None
        flat = extract_path(self.blocked, s, self.goal, self.g)
        if len(flat) == 0:
            return None
        return [(int(u // w), int(u % w)) for u in flat]

    def cost_to_goal(self, start: tuple[int, int]) -> float:
        """The path length (cells) from ``start`` as of the last `plan`; inf when unreachable."""
        g = int(self.g[self._flat(start)])
        return math.inf if g >= INF else g / UNIT


class IncrementalSearch:
    """The `GridSearch` face of D* Lite: `search(grid, start, goal)` like `AStar` and `JumpPoint`,
    but it keeps the search of the last few goals and, asked again for the same goal on a
    grid of the same shape, repairs it for the cells that changed and the start that moved
    instead of searching afresh.  Uniform cost only (other grids go to `AStar`)."""

    name = "dstar_lite"

    def __init__(self, max_expansions: int = 0, keep: int = 3):
        self.max_expansions = max_expansions
        self.keep = keep
        self._searches: dict[tuple, DStarLite] = {}   # (shape, goal) -> search, oldest first
        self.last_repaired = False                     # whether the last search was a repair

    def search(self, grid, start, goal, heuristic_grid=None, tables=True):
        """``heuristic_grid`` and ``tables`` are accepted for a common signature and not used (octile keys)."""
        from fleetd.planning.grid_search import AStar, Cancelled, GridPath, NoPath, check_cells

        if not grid.uniform:
            return AStar(self.max_expansions).search(grid, start, goal)
        check_cells(grid, start, goal)
        key = (grid.blocked.shape, goal)
        d = self._searches.pop(key, None)
        self.last_repaired = d is not None
        if d is None:
            d = DStarLite(grid.blocked, goal)
        else:
            d.move_to(start)
            d.update(grid.blocked)
        self._searches[key] = d
        while len(self._searches) > self.keep:
            self._searches.pop(next(iter(self._searches)))
        cells = d.plan(start, self.max_expansions)
        if cells is None:
            self._searches.pop(key)   # a search stopped part-way is not kept
            if self.max_expansions > 0 and d.expansions >= self.max_expansions:
                raise Cancelled(f"search stopped after {d.expansions} expansions")
            raise NoPath(f"no path from {start} to {goal} ({d.expansions} expansions)")
        return GridPath(np.array(cells, np.int64).reshape(-1, 2), d.cost_to_goal(start), d.expansions, self.name)
