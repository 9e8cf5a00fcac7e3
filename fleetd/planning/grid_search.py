"""Optimal paths on an occupancy grid (S6): plain A* and the constrained A* (Jump Point Search).

`PlanningGrid` is what the searches see: blocked cells and a per-cell step cost (>= 1),
made from the shared `fleetd.mapping.occupancy.OccupancyGrid` with a policy for unknown
cells (blocked, or free at a higher cost).  `AStar` and `JumpPoint` search it and return a
`GridPath` (cells, length in cells, expansions) or raise a typed `PlanningError`.

JPS is exact only on uniform cost; on a grid whose unknown cells cost more it hands the
search to A* and says so in the result (``planner``).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np

from fleetd.mapping.occupancy import OCCUPIED, UNKNOWN, OccupancyGrid


class PlanningError(Exception):
    """A search that cannot give a path; ``code`` says why in one word."""

    code = "planning_error"


class OutsideMap(PlanningError):
    code = "outside_map"


class Occupied(PlanningError):
    code = "occupied"


class NoPath(PlanningError):
    code = "no_path"


class Cancelled(PlanningError):
    code = "cancelled"


Cell = tuple[int, int]   # (row, col)


@dataclass(frozen=True, eq=False)
class PlanningGrid:
    blocked: np.ndarray            # (rows, cols) uint8, 1 = blocked
    cost: np.ndarray               # (rows, cols) float64 >= 1, the cost of entering a cell per unit step
    res_m: float = 1.0
    x0_m: float = 0.0              # west edge of column 0
    y0_m: float = 0.0              # south edge of row 0

    @cached_property
    def uniform(self) -> bool:
        return bool(np.all(self.cost[self.blocked == 0] == 1.0))

    @cached_property
    def buffers(self):
        """Search buffers reused by every query on this grid (one search at a time)."""
        from fleetd.planning.grid_kernels import new_buffers

        return new_buffers(self.blocked.size)

    @cached_property
    def padded(self) -> np.ndarray:
        """The blocked mask with a border of blocked cells, as the search kernels take it."""
        from fleetd.planning.grid_kernels import pad

        return pad(self.blocked)

    def landmarks(self, k: int) -> np.ndarray:
        """The differential heuristic's table for ``k`` landmarks (k x cells, see
        `grid_kernels.landmarks`), computed once per grid and ``k``."""
        from fleetd.planning.grid_kernels import landmarks

        cache = self.__dict__.setdefault("_landmarks", {})
        if k not in cache:
            cache[k] = landmarks(self.padded, k)
        return cache[k]

    def blocking(self, extra: np.ndarray) -> "PlanningGrid":
        """This grid with the cells of ``extra`` (same shape, non-zero = blocked) blocked too, e.g. the
        lidar's and the drone's overlay.  It keeps this grid's costs and shares its search buffers
        (same cells; one search at a time), and is uniform when this one is."""
        out = PlanningGrid(np.ascontiguousarray(self.blocked | (extra != 0), dtype=np.uint8), self.cost,
                           self.res_m, self.x0_m, self.y0_m)
        out.__dict__["buffers"] = self.buffers
        if "uniform" in self.__dict__ and self.uniform:
            out.__dict__["uniform"] = True   # blocking cells cannot make the free cells' costs differ
        return out

    @classmethod
    def from_blocked(cls, blocked: np.ndarray, res_m: float = 1.0, x0_m: float = 0.0, y0_m: float = 0.0):
        b = np.ascontiguousarray(blocked, dtype=np.uint8)
        return cls(b, np.ones(b.shape, np.float64), res_m, x0_m, y0_m)

    @classmethod
    def from_occupancy(cls, occ: OccupancyGrid, unknown: Literal["blocked", "cost"] = "cost",
                       unknown_cost: float = 2.0) -> "PlanningGrid":
        """Occupied cells are blocked; unknown ones are blocked or cost ``unknown_cost`` per step."""
        if unknown_cost < 1.0:
            raise ValueError("unknown_cost must be >= 1 (the heuristic assumes every step costs at least its length)")
        blocked = (occ.cells == OCCUPIED).astype(np.uint8)
        cost = np.ones(occ.cells.shape, np.float64)
        if unknown == "blocked":
            blocked[occ.cells == UNKNOWN] = 1
        else:
            cost[occ.cells == UNKNOWN] = unknown_cost
        return cls(blocked, cost, occ.res_m, occ.x0_m, occ.y0_m)

    def cell_of(self, x_m: float, y_m: float) -> Cell:
        return int(np.floor((y_m - self.y0_m) / self.res_m)), int(np.floor((x_m - self.x0_m) / self.res_m))

    def centre_of(self, cell: Cell) -> tuple[float, float]:
        return self.x0_m + (cell[1] + 0.5) * self.res_m, self.y0_m + (cell[0] + 0.5) * self.res_m


@dataclass(frozen=True)
class GridPath:
    cells: list[Cell]              # start to goal, every cell (consecutive cells are neighbours)
    length: float                  # in cells: straight steps 1, diagonal sqrt(2), times the cost of entered cells
    expansions: int
    planner: str


def check_cells(grid: PlanningGrid, start: Cell, goal: Cell) -> None:
    """Raise `OutsideMap` or `Occupied` for a start or goal cell a search cannot take."""
    h, w = grid.blocked.shape
    for name, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < h and 0 <= c < w):
            raise OutsideMap(f"{name} cell ({r}, {c}) is outside the {h} x {w} grid")
        if grid.blocked[r, c]:
            raise Occupied(f"{name} cell ({r}, {c}) is blocked")


def _unwind(parent: np.ndarray, width: int, start: Cell, goal: Cell) -> list[Cell]:
    from fleetd.planning.grid_kernels import unwind_kernel

    cells = unwind_kernel(parent, width, start[0] * width + start[1], goal[0] * width + goal[1])
    return list(zip(cells[:, 0].tolist(), cells[:, 1].tolist()))


class AStar:
    """8-connected A*, octile heuristic, no corner cutting: the baseline."""

    name = "astar"

    def __init__(self, max_expansions: int = 0):
        self.max_expansions = max_expansions   # 0: no limit; beyond it the search is `Cancelled`

    def search(self, grid: PlanningGrid, start: Cell, goal: Cell, heuristic_grid: PlanningGrid | None = None) -> GridPath:
        """``heuristic_grid`` is accepted for a common signature and not used (octile only)."""
        from fleetd.planning.grid_kernels import astar_kernel

        check_cells(grid, start, goal)
        length, parent, expansions = astar_kernel(grid.padded, grid.cost, start[0], start[1], goal[0], goal[1],
                                                  self.max_expansions, grid.buffers)
        return _result(length, parent, expansions, grid, start, goal, self.name)


class JumpPoint:
    """The constrained A* of S6: expansion along the axes, diagonals only where obstacles force them,
    nodes pruned by the direction of arrival — Jump Point Search, optimal on uniform cost.

    ``landmarks`` > 0 guides it with the differential heuristic of that many landmarks on
    ``heuristic_grid`` (default: the searched grid).  The heuristic stays a lower bound on any
    grid that blocks at least the cells ``heuristic_grid`` blocks (added obstacles only lengthen
    paths), so a map's table serves every overlay of lidar and drone obstacles on it."""

    name = "jump_point"

    def __init__(self, max_expansions: int = 0, landmarks: int = 0):
        self.max_expansions = max_expansions
        self.landmarks = landmarks

    def search(self, grid: PlanningGrid, start: Cell, goal: Cell,
               heuristic_grid: PlanningGrid | None = None) -> GridPath:
        from fleetd.planning.grid_kernels import jps_kernel

        if not grid.uniform:
            return AStar(self.max_expansions).search(grid, start, goal)   # JPS is exact only on uniform cost
        check_cells(grid, start, goal)
        base = grid if heuristic_grid is None else heuristic_grid
        if base is not grid and (base.blocked.shape != grid.blocked.shape or np.any(base.blocked > grid.blocked)):
            raise ValueError("heuristic_grid must block a subset of the searched grid's cells")
        lm = base.landmarks(self.landmarks)
        length, parent, expansions = jps_kernel(grid.padded, start[0], start[1], goal[0], goal[1], self.max_expansions,
                                                grid.buffers, lm)
        return _result(length, parent, expansions, grid, start, goal, self.name)


def _result(length: float, parent: np.ndarray, expansions: int, grid: PlanningGrid, start: Cell, goal: Cell,
            name: str) -> GridPath:
    if length == -2.0:
        raise Cancelled(f"search stopped after {expansions} expansions")
    if length < 0:
        raise NoPath(f"no path from {start} to {goal} ({expansions} cells reachable)")
    return GridPath(_unwind(parent, grid.blocked.shape[1], start, goal), float(length), int(expansions), name)


def _incremental(max_expansions: int = 0):
    from fleetd.planning.dstar_lite import IncrementalSearch

    return IncrementalSearch(max_expansions)


GRID_PLANNERS = {"astar": AStar, "jump_point": JumpPoint, "dstar_lite": _incremental}
