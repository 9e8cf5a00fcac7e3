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
from fleetd.planning.grid_kernels import astar_kernel, jps_route, unwind_kernel
from fleetd.planning.jump_table import swap_patch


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

    @cached_property
    def bitboards(self) -> tuple[np.ndarray, np.ndarray]:
        """The padded mask as 64-bit words, by rows and by columns (`bitboard.bitboards`), for the
        block-based scans."""
        from fleetd.planning.bitboard import bitboards

        return bitboards(self.padded)

    def landmarks(self, k: int) -> np.ndarray:
        """The differential heuristic's table for ``k`` landmarks (cells x k, see
        `landmarks.landmarks`), computed once per grid and ``k``."""
        cache = self.__dict__.setdefault("_landmarks", {})
        if k not in cache:
            from fleetd.planning.landmarks import landmarks

            cache[k] = landmarks(self.padded, k)
        return cache[k]

    def comes_from(self, other: "PlanningGrid") -> bool:
        """Whether this grid was made by ``other.blocking(...)`` (so blocks all that it blocks)."""
        return self.__dict__.get("_table_source", (None,))[0] is other

    @property
    def has_jump_table(self) -> bool:
        return "_jump_table" in self.__dict__

    def jump_table(self) -> np.ndarray:
        """JPS+'s table of this grid (`jump_table.jump_table`), made once per grid: for a grid from
        `blocking`, the table of the grid it came from (if made) copied and patched, else built."""
        table = self.__dict__.get("_jump_table")
        if table is None:
            from fleetd.planning.jump_table import jump_table

            patch = self.jump_patch()
            if patch is not None:
                table = self.__dict__["_table_source"][0].jump_table().copy()
                swap_patch(table, patch[0], patch[1].copy())
            else:
                table = jump_table(self.padded)
            self.__dict__["_jump_table"] = table
        return table

    def jump_patch(self) -> tuple[np.ndarray, np.ndarray] | None:
        """For a grid from `blocking` whose source has its jump table: that table's changes for the
        added cells (`jump_table.jump_table_patch`), made once; else None."""
        if "_jump_patch" not in self.__dict__:
            source = self.__dict__.get("_table_source")
            patch = None
            if source is not None and source[0].has_jump_table:
                from fleetd.planning.jump_table import jump_table_patch

                added = np.flatnonzero((source[1] != 0) & (source[0].blocked == 0))
                patch = jump_table_patch(source[0].jump_table(), self.padded, added)
            self.__dict__["_jump_patch"] = patch
        return self.__dict__["_jump_patch"]

    def blocking(self, extra: np.ndarray) -> "PlanningGrid":
        """This grid with the cells of ``extra`` (same shape, non-zero = blocked) blocked too, e.g. the
        lidar's and the drone's overlay.  It keeps this grid's costs and shares its search buffers
        (same cells; one search at a time), and is uniform when this one is."""
        out = PlanningGrid(np.ascontiguousarray(self.blocked | (extra != 0), dtype=np.uint8), self.cost,
                           self.res_m, self.x0_m, self.y0_m)
        out.__dict__["buffers"] = self.buffers
        out.__dict__["_table_source"] = (self, extra)   # its jump table: this one's, repaired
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


@dataclass(frozen=True, eq=False)
class GridPath:
    route: np.ndarray              # (n, 2) int64 rows and columns, start to goal, every cell (neighbours)
    length: float                  # in cells: straight steps 1, diagonal sqrt(2), times the cost of entered cells
    expansions: int
    planner: str

    @cached_property
    def cells(self) -> list[Cell]:
        """``route`` as a list of (row, col), made when first asked for."""
        return list(zip(self.route[:, 0].tolist(), self.route[:, 1].tolist()))


def check_cells(grid: PlanningGrid, start: Cell, goal: Cell) -> None:
    """Raise `OutsideMap` or `Occupied` for a start or goal cell a search cannot take."""
    h, w = grid.blocked.shape
    blocked = grid.padded       # a border of blocked cells: one lookup answers both questions
    if 0 <= start[0] < h and 0 <= start[1] < w and 0 <= goal[0] < h and 0 <= goal[1] < w and \
            not blocked[start[0] + 1, start[1] + 1] and not blocked[goal[0] + 1, goal[1] + 1]:
        return
    for name, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < h and 0 <= c < w):
            raise OutsideMap(f"{name} cell ({r}, {c}) is outside the {h} x {w} grid")
        if grid.blocked[r, c]:
            raise Occupied(f"{name} cell ({r}, {c}) is blocked")


class AStar:
    """8-connected A*, octile heuristic, no corner cutting: the baseline."""

    name = "astar"

    def __init__(self, max_expansions: int = 0):
        self.max_expansions = max_expansions   # 0: no limit; beyond it the search is `Cancelled`

    def search(self, grid: PlanningGrid, start: Cell, goal: Cell, heuristic_grid: PlanningGrid | None = None,
               tables: bool = True) -> GridPath:
        """``heuristic_grid`` and ``tables`` are accepted for a common signature and not used (octile only)."""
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
    paths), so a map's table serves every overlay of lidar and drone obstacles on it.

    ``table`` reads the scans from the grid's JPS+ table (`PlanningGrid.jump_table`, made on
    the first search of a grid) instead of scanning: the same path, in fewer steps a query.
    An overlay's search uses the map's table with the overlay's changes swapped in for the
    search and out after it (`PlanningGrid.jump_patch`): one search at a time, as with the
    shared buffers.

    Without a table the straight scans go 64 cells a step on the grid's bits
    (`PlanningGrid.bitboards`; ``blocks=False``: cell by cell): the same jump points either way.

    ``tables=False`` in `search` leaves both tables alone (neither made nor read): the plain
    search, octile heuristic and scans, for a grid whose tables are still being built."""

    name = "jump_point"

    def __init__(self, max_expansions: int = 0, landmarks: int = 0, table: bool = False, blocks: bool = True):
        self.max_expansions = max_expansions
        self.landmarks = landmarks
        self.table = table
        self.blocks = blocks

    def search(self, grid: PlanningGrid, start: Cell, goal: Cell,
               heuristic_grid: PlanningGrid | None = None, tables: bool = True) -> GridPath:
        if not grid.uniform:
            return AStar(self.max_expansions).search(grid, start, goal)   # JPS is exact only on uniform cost
        check_cells(grid, start, goal)
        base = grid if heuristic_grid is None else heuristic_grid
        if base is not grid and not grid.comes_from(base):
            if base.blocked.shape != grid.blocked.shape or np.any(base.blocked > grid.blocked):
                raise ValueError("heuristic_grid must block a subset of the searched grid's cells")
        lm = base.landmarks(self.landmarks if tables else 0)
        args = (grid.padded, start[0], start[1], goal[0], goal[1], self.max_expansions, grid.buffers, lm)
        use_table = self.table and tables
        patch = None if not use_table or grid.has_jump_table else grid.jump_patch()
        if not use_table:
            length, route, expansions = jps_route(*args, None, grid.bitboards if self.blocks else None)
        elif patch is None:
            length, route, expansions = jps_route(*args, grid.jump_table(), None)
        else:
            # the map's table, patched for the overlay's cells for this search and restored after it
            table = grid.__dict__["_table_source"][0].jump_table()
            swap_patch(table, *patch)
            try:
                length, route, expansions = jps_route(*args, table, None)
            finally:
                swap_patch(table, *patch)
        if length < 0:
            _result(length, None, expansions, grid, start, goal, self.name)   # raises the typed error
        return GridPath(route, length, expansions, self.name)


def _result(length: float, parent: np.ndarray, expansions: int, grid: PlanningGrid, start: Cell, goal: Cell,
            name: str) -> GridPath:
    if length == -2.0:
        raise Cancelled(f"search stopped after {expansions} expansions")
    if length < 0:
        raise NoPath(f"no path from {start} to {goal} ({expansions} cells reachable)")
    w = grid.blocked.shape[1]
    return GridPath(unwind_kernel(parent, w, start[0] * w + start[1], goal[0] * w + goal[1]), float(length),
                    int(expansions), name)


def _incremental(max_expansions: int = 0):
    from fleetd.planning.dstar_lite import IncrementalSearch

    return IncrementalSearch(max_expansions)


GRID_PLANNERS = {"astar": AStar, "jump_point": JumpPoint, "dstar_lite": _incremental}
