"""From a grid path to a short polyline: line-of-sight shortcuts checked against the grid.

A grid path turns in 45° steps and hugs cells; the leader should drive straight wherever it
can.  Greedy string pulling: from each kept vertex, jump to the farthest later path cell
still in sight, where "in sight" means that every cell the segment between the two cell
centres touches (its supercover) is free.  Run it on the inflated grid and the shortcut
keeps the robot's clearance.
"""
from __future__ import annotations

import math

import numpy as np

Cell = tuple[int, int]


def supercover(a: Cell, b: Cell) -> list[Cell]:
    """Every cell the segment between the centres of cells a and b passes through (corners included)."""
    (r0, c0), (r1, c1) = a, b
    dr, dc = r1 - r0, c1 - c0
    n_r, n_c = abs(dr), abs(dc)
    step_r, step_c = (1 if dr > 0 else -1), (1 if dc > 0 else -1)
    r, c = r0, c0
    out = [(r, c)]
    i_r = i_c = 0
    while i_r < n_r or i_c < n_c:
        # compare the crossing of the next horizontal and vertical cell edges: (0.5 + i) / n
        lhs, rhs = (1 + 2 * i_c) * n_r, (1 + 2 * i_r) * n_c
        if lhs == rhs:           # through a corner: both neighbours count
            out.append((r + step_r, c))
            out.append((r, c + step_c))
            r, c = r + step_r, c + step_c
            i_r, i_c = i_r + 1, i_c + 1
        elif lhs < rhs:          # the vertical edge (next column) comes first
            c += step_c
            i_c += 1
        else:
            r += step_r
            i_r += 1
        out.append((r, c))
    return out


def in_sight(blocked: np.ndarray, a: Cell, b: Cell) -> bool:
    h, w = blocked.shape
    for r, c in supercover(a, b):
        if not (0 <= r < h and 0 <= c < w) or blocked[r, c]:
            return False
    return True


def shortcut(cells: list[Cell], blocked: np.ndarray) -> list[Cell]:
    """The path's kept vertices: first and last cell and the turns that sight lines cannot skip."""
    if len(cells) <= 2:
        return list(cells)
    out = [cells[0]]
    i = 0
    while i < len(cells) - 1:
        # the farthest visible cell; scan back from the end (paths are short after JPS anyway)
        j = len(cells) - 1
        while j > i + 1 and not in_sight(blocked, cells[i], cells[j]):
            j -= 1
        out.append(cells[j])
        i = j
    return out


def polyline_length(points: list[tuple[float, float]]) -> float:
    return sum(math.dist(a, b) for a, b in zip(points[:-1], points[1:]))
