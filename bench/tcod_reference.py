"""python-tcod's C pathfinder (libtcod's A*, from PyPI: ``tcod``) on the planners' movement rules,
a reference the planning benchmark measures in the same run.

The graph is tcod's `CustomGraph`: 8-connected, a diagonal edge only from a cell whose two
neighbours it passes between are free (no corner cutting, as the Moving AI benchmark and our
planners), with integer edge costs 2378 and 3363 (3363/2378 is √2 within 7e-8, so a path's
cost orders as its length does) and the octile heuristic on the same costs.  A query is one
`Pathfinder` (a root at the start, ``path_to`` the goal), as the library is used; its answer's
length is measured on the cells it returns, so the benchmark checks it like ours.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import tcod.path

STRAIGHT, DIAGONAL = 2378, 3363


@dataclass(frozen=True)
class TcodPath:
    length: float           # cells, diagonal √2
    expansions: None = None  # tcod does not report them


class TcodAStar:
    """``search(grid, start, goal)`` like our planners' (``grid`` is ignored: the graph is built
    from the blocked mask given here, once per map)."""

    def __init__(self, blocked: np.ndarray):
        free = blocked == 0
        h, w = free.shape
        cost = free.astype(np.int8)
        graph = tcod.path.CustomGraph(free.shape)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                if dr and dc:
                    # from (i, j): (i + dr, j) and (i, j + dc) free
                    along_rows = np.zeros_like(free)
                    along_rows[max(0, -dr):h - max(0, dr), :] = free[max(0, dr):h + min(0, dr), :]
                    along_cols = np.zeros_like(free)
                    along_cols[:, max(0, -dc):w - max(0, dc)] = free[:, max(0, dc):w + min(0, dc)]
                    graph.add_edge((dr, dc), DIAGONAL, cost=cost, condition=(along_rows & along_cols).astype(np.int8))
                else:
                    graph.add_edge((dr, dc), STRAIGHT, cost=cost)
        graph.set_heuristic(cardinal=STRAIGHT, diagonal=DIAGONAL)
        self._graph = graph

    def search(self, _grid, start: tuple[int, int], goal: tuple[int, int]) -> TcodPath:
        finder = tcod.path.Pathfinder(self._graph)
        finder.add_root(start)
        cells = finder.path_to(goal)
        if len(cells) == 0 or tuple(cells[-1]) != tuple(goal):     # no way
            return TcodPath(float("inf"))
        steps = np.abs(np.diff(cells, axis=0)).sum(axis=1)
        return TcodPath(float((steps == 1).sum() + np.sqrt(2.0) * (steps == 2).sum()))
