"""Compiled search kernels on an 8-connected grid (numba): A* and Jump Point Search.

Movement rules (those of the Moving AI benchmarks): 8-connected, a straight step costs 1
cell and a diagonal one sqrt(2), and **no corner cutting** — a diagonal step is legal only
when both orthogonal cells beside it are free.  A* may weight each step by the cost of the
cell it enters (>= 1); JPS needs uniform cost and is exact only then.

JPS (Harabor & Grastien, AAAI 2011) in its no-corner-cutting form: a straight scan stops at
a cell with a forced neighbour (a free cell beside it whose cell one step back is
blocked); a diagonal scan stops where either of its two straight scans finds something.
Straight scans go cell by cell, or 64 cells a step on the grid's bits (`fleetd.planning.bitboard`).
Each jump point is a search node; the cells between are never expanded, which is why it
expands far fewer nodes than A* and still returns an optimal path.  Given a JPS+ jump table
(`fleetd.planning.jump_table`, Harabor & Grastien, ICAPS 2014), `jps_kernel` reads each scan
from it (`_table_jump`) instead of walking the cells.

The kernels take ``blocked`` (uint8, 1 = blocked, with a border of blocked cells: `pad`) and
reusable search buffers (`new_buffers`: no per-query allocation or fill), and return the parent of every closed
node (flat index, -1 for none), the path length and the number of expansions; the
callers in `fleetd.planning.grid_search` turn that into cells.  numba compiles them on
first use (cached on disk); a board never imports this module.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from fleetd.planning.bitboard import block_jump_straight

SQRT2 = math.sqrt(2.0)
# A block scan's first steps go cell by cell: on dense maps most scans end within them.  One step
# measured best here (`bench.run --only planning`, rows ``jump_point_blocks_*``; 2 and 4 were
# slower on rooms and streets and gained little on random512).
SCALAR_STEPS = 1


@njit(cache=True, inline="always")
def _free(blocked, r, c):
    # ``blocked`` carries a border of blocked cells (see `pad`): no bounds test is needed
    return blocked[r + 1, c + 1] == 0


@njit(cache=True, inline="always")
def _can_step(blocked, r, c, dr, dc):
    """Whether the step (dr, dc) from a free cell (r, c) is allowed: its target free and, for a
    diagonal, both cells beside it free (no corner cutting)."""
    if not _free(blocked, r + dr, c + dc):
        return False
    return dr == 0 or dc == 0 or (_free(blocked, r + dr, c) and _free(blocked, r, c + dc))


# Direction k of the JPS+ jump table (`fleetd.planning.jump_table`) is (DR[k], DC[k]): even k straight (N, E, S, W), odd k diagonal (NE, SE, SW, NW).
DR = np.array([-1, -1, 0, 1, 1, 1, 0, -1], np.int64)
DC = np.array([0, 1, 1, 1, 0, -1, -1, -1], np.int64)
_INDEX = np.array([7, 0, 1, 6, -1, 2, 5, 4, 3], np.int64)   # (dr + 1) * 3 + (dc + 1) -> k


@njit(cache=True, inline="always")
def _dir(dr, dc):
    return _INDEX[(dr + 1) * 3 + (dc + 1)]


def pad(blocked: np.ndarray) -> np.ndarray:
    """The grid with a one-cell border of blocked cells, as the kernels take it."""
    out = np.ones((blocked.shape[0] + 2, blocked.shape[1] + 2), np.uint8)
    out[1:-1, 1:-1] = blocked
    return out


@njit(cache=True, inline="always")
def _octile(r0, c0, r1, c1):
    dr, dc = abs(r1 - r0), abs(c1 - c0)
    return max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)


@njit(cache=True, inline="always")
def _heuristic(r, c, w, gr, gc, lm):
    """The octile distance, raised by the differential heuristic of the landmarks ``lm`` (cells x k x
    2, each cell's straight and diagonal steps from each landmark, `landmarks.landmarks`; k may be
    0): |d(L, goal) - d(L, n)| <= d(n, goal) for every landmark L by the triangle inequality, so the
    max stays admissible and consistent."""
    h = _octile(r, c, gr, gc)
    n, goal = r * w + c, gr * w + gc
    for i in range(lm.shape[1]):
        d = abs((np.float64(lm[n, i, 0]) - np.float64(lm[goal, i, 0]))
                + (np.float64(lm[n, i, 1]) - np.float64(lm[goal, i, 1])) * SQRT2)
        if d > h:
            h = d
    return h


# -- a binary min-heap of (key, value) in two arrays ------------------------------------
@njit(cache=True)
def _push(keys, vals, n, key, val):
    if n == keys.shape[0]:
        new_keys = np.empty(2 * n, np.float64)
        new_vals = np.empty(2 * n, np.int64)
        new_keys[:n] = keys
        new_vals[:n] = vals
        keys, vals = new_keys, new_vals
    i = n
    keys[i], vals[i] = key, val
    while i > 0:
        p = (i - 1) // 2
        if keys[p] <= keys[i]:
            break
        keys[p], keys[i] = keys[i], keys[p]
        vals[p], vals[i] = vals[i], vals[p]
        i = p
    return keys, vals, n + 1


@njit(cache=True)
def _pop(keys, vals, n):
    key, val = keys[0], vals[0]
    n -= 1
    keys[0], vals[0] = keys[n], vals[n]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= n:
            break
        m = left
        if left + 1 < n and keys[left + 1] < keys[left]:
            m = left + 1
        if keys[i] <= keys[m]:
            break
        keys[m], keys[i] = keys[i], keys[m]
        vals[m], vals[i] = vals[i], vals[m]
        i = m
    return key, val, n


@njit(cache=True)
def _start_search(buf, sr, sc, gr, gc, w):
    """Reset the reusable buffers for one query (by bumping the generation: no O(cells) fill) and
    open the start.  ``buf`` = (g, parent, seen, closed, gen): a cell's g and parent count only
    where ``seen == gen``, and it is closed where ``closed == gen``."""
    g, parent, seen, closed, gen_arr = buf
    gen_arr[0] += 1
    gen = gen_arr[0]
    keys = np.empty(1024, np.float64)
    vals = np.empty(1024, np.int64)
    start, goal = sr * w + sc, gr * w + gc
    g[start] = 0.0
    parent[start] = -1
    seen[start] = gen
    keys, vals, n = _push(keys, vals, 0, _octile(sr, sc, gr, gc), start)
    return g, parent, seen, closed, gen, keys, vals, n, start, goal


def new_buffers(cells: int):
    """Search buffers for a grid of ``cells`` cells, reused across queries (see `_start_search`)."""
    return (np.empty(cells, np.float64), np.full(cells, -1, np.int64), np.zeros(cells, np.uint32),
            np.zeros(cells, np.uint32), np.zeros(1, np.uint32))


# Ties on f are broken toward the larger g (deeper nodes first): fewer expansions, same length.
TIE = 1e-9


@njit(cache=True)
def astar_kernel(blocked, cost, sr, sc, gr, gc, max_expansions, buf):
    h, w = blocked.shape[0] - 2, blocked.shape[1] - 2
    g, parent, seen, closed, gen, keys, vals, n, start, goal = _start_search(buf, sr, sc, gr, gc, w)
    expansions = 0
    while n > 0:
        _, node, n = _pop(keys, vals, n)
        if closed[node] == gen:
            continue
        closed[node] = gen
        expansions += 1
        if node == goal:
            return g[goal], parent, expansions
        if max_expansions > 0 and expansions >= max_expansions:
            return -2.0, parent, expansions
        r, c = node // w, node % w
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                if not _can_step(blocked, r, c, dr, dc):
                    continue
                rr, cc = r + dr, c + dc
                nb = rr * w + cc
                if closed[nb] == gen:
                    continue
                step = (SQRT2 if dr != 0 and dc != 0 else 1.0) * cost[rr, cc]
                ng = g[node] + step
                if seen[nb] != gen or ng < g[nb]:
                    seen[nb] = gen
                    g[nb] = ng
                    parent[nb] = node
                    keys, vals, n = _push(keys, vals, n, ng + _octile(rr, cc, gr, gc) - TIE * ng, nb)
    return -1.0, parent, expansions


@njit(cache=True, inline="always")
def _forced(blocked, r, c, dr, dc):
    """Whether the free cell (r, c), reached by a straight step (dr, dc), has a forced neighbour:
    a free cell beside it whose cell one step back is blocked (a straight scan stops here)."""
    if dc != 0:
        return (_free(blocked, r - 1, c) and not _free(blocked, r - 1, c - dc)) or \
               (_free(blocked, r + 1, c) and not _free(blocked, r + 1, c - dc))
    return (_free(blocked, r, c - 1) and not _free(blocked, r - dr, c - 1)) or \
           (_free(blocked, r, c + 1) and not _free(blocked, r - dr, c + 1))


@njit(cache=True, inline="always")
def _scan_step(blocked, r, c, dr, dc, gr, gc):
    """A straight scan's step onto (r, c), reached going (dr, dc): -1 blocked (the scan ends with
    nothing), 1 the goal or a forced neighbour (the scan ends here), 0 on."""
    if not _free(blocked, r, c):
        return -1
    if (r == gr and c == gc) or _forced(blocked, r, c, dr, dc):
        return 1
    return 0


@njit(cache=True)
def _jump_straight(blocked, r, c, dr, dc, gr, gc):
    """Scan from (r, c) along a straight direction; the jump point's (row, col), or (-1, -1)."""
    while True:
        r += dr
        c += dc
        step = _scan_step(blocked, r, c, dr, dc, gr, gc)
        if step != 0:
            return (r, c) if step > 0 else (-1, -1)


@njit(cache=True, inline="always")
def _straight(blocked, bits, r, c, dr, dc, gr, gc):
    """A straight scan cell by cell (``bits`` None) or 64 cells a word (`bitboard.block_jump_straight`)
    after ``SCALAR_STEPS`` cell by cell."""
    if bits is None:
        return _jump_straight(blocked, r, c, dr, dc, gr, gc)
    for _ in range(SCALAR_STEPS):
        r += dr
        c += dc
        step = _scan_step(blocked, r, c, dr, dc, gr, gc)
        if step != 0:
            return (r, c) if step > 0 else (-1, -1)
    return block_jump_straight(bits, r, c, dr, dc, gr, gc)


@njit(cache=True)
def _jump(blocked, r, c, dr, dc, gr, gc, bits):
    """The jump point reached from (r, c) going (dr, dc), or (-1, -1); ``bits``: the grid's
    `bitboard.bitboards` for block-based straight scans, or None."""
    if dr == 0 or dc == 0:
        return _straight(blocked, bits, r, c, dr, dc, gr, gc)
    while True:
        if not (_free(blocked, r + dr, c) and _free(blocked, r, c + dc) and _free(blocked, r + dr, c + dc)):
            return -1, -1
        r += dr
        c += dc
        if r == gr and c == gc:
            return r, c
        if _straight(blocked, bits, r, c, 0, dc, gr, gc)[0] != -1 or \
                _straight(blocked, bits, r, c, dr, 0, gr, gc)[0] != -1:
            return r, c


@njit(cache=True)
def _sign(x):
    return (x > 0) - (x < 0)


@njit(cache=True, inline="always")
def _pruned_directions(blocked, r, c, p, w, dirs):
    """The directions worth trying from the node (r, c) whose parent is the flat cell ``p`` (-1: the
    start, all 8), written as (dr, dc) rows of ``dirs``; returns how many."""
    k = 0
    if p < 0:
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr != 0 or dc != 0:
                    dirs[k, 0], dirs[k, 1] = dr, dc
                    k += 1
        return k
    dr, dc = _sign(r - p // w), _sign(c - p % w)
    if dr != 0 and dc != 0:
        dirs[0, 0], dirs[0, 1] = dr, 0
        dirs[1, 0], dirs[1, 1] = 0, dc
        dirs[2, 0], dirs[2, 1] = dr, dc
        return 3
    if dc != 0:
        # Going along a row: straight on, and round a forced neighbour on either side (a free
        # cell beside us whose cell one step back is blocked); the other cells beside us are
        # reached at least as short without passing here.
        dirs[0, 0], dirs[0, 1] = 0, dc
        k = 1
        for side in (-1, 1):
            if _free(blocked, r + side, c) and not _free(blocked, r + side, c - dc):
                dirs[k, 0], dirs[k, 1] = side, 0
                dirs[k + 1, 0], dirs[k + 1, 1] = side, dc
                k += 2
        return k
    dirs[0, 0], dirs[0, 1] = dr, 0
    k = 1
    for side in (-1, 1):
        if _free(blocked, r, c + side) and not _free(blocked, r - dr, c + side):
            dirs[k, 0], dirs[k, 1] = 0, side
            dirs[k + 1, 0], dirs[k + 1, 1] = dr, side
            k += 2
    return k


@njit(cache=True, inline="always")
def _table_jump(table, r, c, dr, dc, gr, gc):
    """`_jump` read from a JPS+ jump table (`fleetd.planning.jump_table`: per cell and direction the
    steps to the next jump point, or minus the free steps to the wall).  The table knows no goal:
    a scan that reaches the goal gives the goal, and a diagonal gives the cell level with the goal
    where that cell's straight scan reaches it, as a scanning diagonal stops there."""
    e = np.int64(table[r, c, _dir(dr, dc)])
    reach = e if e > 0 else -e
    if dr == 0:
        if gr == r and _sign(gc - c) == dc and abs(gc - c) <= reach:
            return gr, gc
    elif dc == 0:
        if gc == c and _sign(gr - r) == dr and abs(gr - r) <= reach:
            return gr, gc
    else:
        ar, ac = abs(gr - r), abs(gc - c)
        level = min(ar, ac)
        if _sign(gr - r) == dr and _sign(gc - c) == dc and level <= reach:
            lr, lc = r + level * dr, c + level * dc
            if ar < ac:
                t, e2 = ac - ar, np.int64(table[lr, lc, _dir(0, dc)])
            else:
                t, e2 = ar - ac, np.int64(table[lr, lc, _dir(dr, 0)])
            if t == 0 or level == e or t <= (e2 if e2 > 0 else -e2):
                return lr, lc
    if e > 0:
        return r + e * dr, c + e * dc
    return -1, -1


@njit(cache=True)
def jps_kernel(blocked, sr, sc, gr, gc, max_expansions, buf, lm, table, bits):
    """JPS; ``table`` None scans the grid (`_jump`: cell by cell, or with ``bits`` 64 cells a word), a
    JPS+ jump table is read instead (`_table_jump`): the same nodes in the same order every way, so
    the same path."""
    h, w = blocked.shape[0] - 2, blocked.shape[1] - 2
    g, parent, seen, closed, gen, keys, vals, n, start, goal = _start_search(buf, sr, sc, gr, gc, w)
    expansions = 0
    dirs = np.empty((8, 2), np.int64)
    while n > 0:
        _, node, n = _pop(keys, vals, n)
        if closed[node] == gen:
            continue
        closed[node] = gen
        expansions += 1
        if node == goal:
            return g[goal], parent, expansions
        if max_expansions > 0 and expansions >= max_expansions:
            return -2.0, parent, expansions
        r, c = node // w, node % w
        k = _pruned_directions(blocked, r, c, parent[node], w, dirs)
        for i in range(k):
            if table is None:
                jr, jc = _jump(blocked, r, c, dirs[i, 0], dirs[i, 1], gr, gc, bits)
            else:
                jr, jc = _table_jump(table, r, c, dirs[i, 0], dirs[i, 1], gr, gc)
            if jr < 0:
                continue
            nb = jr * w + jc
            if closed[nb] == gen:
                continue
            ng = g[node] + _octile(r, c, jr, jc)
            if seen[nb] != gen or ng < g[nb]:
                seen[nb] = gen
                g[nb] = ng
                parent[nb] = node
                keys, vals, n = _push(keys, vals, n, ng + _heuristic(jr, jc, w, gr, gc, lm) - TIE * ng, nb)
    return -1.0, parent, expansions


@njit(cache=True)
def jps_route(blocked, sr, sc, gr, gc, max_expansions, buf, lm, table, bits):
    """`jps_kernel` and the path's cells (n x 2, `unwind_kernel`; 0 x 2 when there is none) in one
    call from Python: (length, cells, expansions)."""
    length, parent, expansions = jps_kernel(blocked, sr, sc, gr, gc, max_expansions, buf, lm, table, bits)
    if length < 0:
        return length, np.empty((0, 2), np.int64), expansions
    w = blocked.shape[1] - 2
    return length, unwind_kernel(parent, w, sr * w + sc, gr * w + gc), expansions


@njit(cache=True)
def unwind_kernel(parent, w, start, goal):
    """The cells (n x 2: row, col) from ``start`` to ``goal`` (flat indices) by the parents, with the
    cells between consecutive nodes filled in (diagonal steps first, then straight)."""
    nodes = 1
    node = goal
    while node != start:
        node = parent[node]
        nodes += 1
    chain = np.empty(nodes, np.int64)
    node = goal
    for i in range(nodes - 1, -1, -1):
        chain[i] = node
        if i:
            node = parent[node]
    total = 1
    for i in range(1, nodes):
        a, b = chain[i - 1], chain[i]
        total += max(abs(b // w - a // w), abs(b % w - a % w))
    out = np.empty((total, 2), np.int64)
    r, c = start // w, start % w
    out[0, 0], out[0, 1] = r, c
    k = 1
    for i in range(1, nodes):
        br, bc = chain[i] // w, chain[i] % w
        while r != br or c != bc:
            r += (br > r) - (br < r)
            c += (bc > c) - (bc < c)
            out[k, 0], out[k, 1] = r, c
            k += 1
    return out
