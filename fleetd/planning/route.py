"""Grid route planners behind `GlobalPlanner`: the world map rasterised, searched, shortened.

The world map (bounds and obstacle polygons) becomes an occupancy grid of ``res_m`` cells,
obstacles inflated by ``inflate_m`` (the robot's radius plus a margin), built once per map
and reused.  The search (`AStar` or `JumpPoint`) runs between the cells of the start and the
goal; a start inside the inflation (a robot that drifted close to an obstacle) searches from
the nearest free cell.  The grid path is shortened by line-of-sight shortcuts on the same
inflated grid, and the route is the kept vertices' centres, ending exactly at the goal.

The grid's precomputed tables (`JumpPoint`'s landmarks and jump table) are made with the grid,
or, for a planner given a ``background`` runner (the station's, from the runtime: a thread,
`fleetd.runtime.table_thread`), beside the caller (`TableBuild`): the plain search serves
until the caller adopts the finished tables (`GridRoutePlanner.adopt_tables`), at a moment of
its choosing, so that a recorded station and its replay switch at the same input.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Callable, Protocol

import numpy as np

from fleetd.mapping.occupancy import build_occupancy
from fleetd.mapping.world_map import WorldMap
from fleetd.planning.grid_search import GRID_PLANNERS, AStar, JumpPoint, Occupied, PlanningGrid
from fleetd.planning.smoothing import in_sight, shortcut

Point = tuple[float, float]


def world_grid(world: WorldMap, res_m: float, inflate_m: float) -> PlanningGrid:
    bounds = (world.x_min, world.y_min, world.x_max, world.y_max)
    rows = int(math.ceil((world.y_max - world.y_min) / res_m))
    cols = int(math.ceil((world.x_max - world.x_min) / res_m))
    occ = build_occupancy(bounds, res_m, [ob.polygon.array for ob in world.obstacles], np.ones((rows, cols), bool),
                          inflate_m)
    return PlanningGrid.from_occupancy(occ, unknown="blocked")


def nearest_free(blocked: np.ndarray, cell: tuple[int, int], max_cells: int = 20) -> tuple[int, int] | None:
    """The free cell nearest to ``cell`` (breadth-first, 8-connected) within ``max_cells`` steps."""
    h, w = blocked.shape
    seen = {cell}
    queue = deque([(cell, 0)])
    while queue:
        (r, c), d = queue.popleft()
        if 0 <= r < h and 0 <= c < w and not blocked[r, c]:
            return r, c
        if d >= max_cells:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                nb = (r + dr, c + dc)
                if nb not in seen:
                    seen.add(nb)
                    queue.append((nb, d + 1))
    return None


class Runner(Protocol):
    """What runs a `TableBuild` beside its caller (a thread): alive until the build is done."""

    def is_alive(self) -> bool: ...

    def join(self) -> None: ...


class TableBuild:
    """A grid's precomputed tables to make beside the caller: ``landmarks`` columns of the
    differential heuristic and (``table``) the jump table.  `run` makes them (their kernels are
    ``nogil``); the ``runner`` that runs it (a thread, `fleetd.runtime.table_thread`) says when
    it is done and sets ``seconds``, its wall time; ``error``: why it failed, or None."""

    def __init__(self, grid: PlanningGrid, landmarks: int, table: bool):
        self.grid, self.landmarks, self.table = grid, landmarks, table
        self.seconds: float | None = None
        self.error: str | None = None
        self.runner: Runner | None = None

    def run(self) -> None:
        try:
            self.grid.landmarks(self.landmarks)
            if self.table:
                self.grid.jump_table()
        except Exception as exc:    # noqa: BLE001 -- the plain search serves on; the caller reports it
            self.error = f"{type(exc).__name__}: {exc}"

    @property
    def done(self) -> bool:
        return self.runner is not None and not self.runner.is_alive()

    def wait(self) -> None:
        if self.runner is not None:
            self.runner.join()


class GridRoutePlanner:
    """``search`` on the world map's grid; the lidar's and the drone's cells come as an overlay
    that only adds blocked cells, so a heuristic table of the map (`JumpPoint`'s landmarks)
    serves every plan on it.  Given ``background`` (a runner: it starts a `TableBuild` and
    returns what runs it) its tables are built beside the caller (see the module's docstring)."""

    def __init__(self, search, res_m: float = 0.25, inflate_m: float = 0.6,
                 background: Callable[[TableBuild], Runner] | None = None):
        self.search = search
        self.name = search.name
        self.res_m, self.inflate_m = res_m, inflate_m
        self.background = background
        self._grid: tuple[WorldMap, PlanningGrid] | None = None
        self._build: TableBuild | None = None
        self._tables_for: PlanningGrid | None = None    # the grid whose tables the searches read
        self._adopted: TableBuild | None = None          # the last build handed to `adopt_tables`
        self.last_expansions = 0

    @staticmethod
    def with_overlay(grid: PlanningGrid, overlay: np.ndarray | None) -> PlanningGrid:
        if overlay is None or not overlay.any():
            return grid
        return grid.blocking(overlay)

    def route_blocked(self, world: WorldMap, start: Point, route: list[Point], overlay: np.ndarray | None) -> bool:
        """Whether any leg of the remaining route crosses a blocked cell.  A start inside an obstacle's
        inflation is judged from the nearest free cell, as `plan` starts its search there: else the
        way out of the inflation would count as blocked, and every re-plan would be blocked again."""
        grid = self.with_overlay(self.grid(world), overlay)
        cells = [grid.cell_of(*p) for p in [start] + list(route)]
        blocked = grid.blocked
        h, w = blocked.shape
        if 0 <= cells[0][0] < h and 0 <= cells[0][1] < w and blocked[cells[0]]:
            cells[0] = nearest_free(blocked, cells[0]) or cells[0]
            if blocked[cells[0]]:
                blocked = blocked.copy()
                blocked[cells[0]] = 0
        return any(not in_sight(blocked, a, b) for a, b in zip(cells[:-1], cells[1:]))

    def warm_up(self) -> None:
        """Compile the search kernel now (numba compiles on first use, seconds on a fresh install),
        so that the first goal request or plan of a mission does not stall the station."""
        tiny = PlanningGrid.from_blocked(np.zeros((3, 3), np.uint8))
        self.search.search(tiny, (0, 0), (2, 2))
        extra = np.zeros((3, 3), np.uint8)
        extra[1, 1] = 1    # the same goal again after a change: the repair kernels (D* Lite's, the jump table's)
        self.search.search(tiny.blocking(extra), (0, 1), (2, 2), heuristic_grid=tiny)
        self.search.search(tiny, (0, 0), (2, 2), tables=False)    # the plain search, while tables are built

    def grid(self, world: WorldMap) -> PlanningGrid:
        """The world map's grid (no overlay), built once per map, with its heuristic table and, for a
        search that reads one, its jump table (an overlay's is this one repaired): made here, or
        with ``background`` started as a `TableBuild`."""
        if self._grid is None or self._grid[0] != world:
            grid = world_grid(world, self.res_m, self.inflate_m)
            k = getattr(self.search, "landmarks", 0)
            table = getattr(self.search, "table", False) and grid.uniform
            if self.background is not None and (k or table):
                self._build = TableBuild(grid, k, table)
                self._build.runner = self.background(self._build)
            else:
                grid.landmarks(k)
                if table:
                    grid.jump_table()
                self._tables_for = grid
            self._grid = (world, grid)
        return self._grid[1]

    @property
    def tables_ready(self) -> bool:
        """Whether the searches read the current grid's tables (else the plain search serves)."""
        return self._grid is not None and self._tables_for is self._grid[1]

    def tables_built(self) -> TableBuild | None:
        """The current grid's background build, once it has finished and until it is adopted."""
        b = self._build
        if b is None or not b.done or b is self._adopted or self._grid is None or b.grid is not self._grid[1]:
            return None
        return b

    def adopt_tables(self) -> TableBuild | None:
        """From now on the searches read the current grid's tables, built in the background (waited
        for if still running); the build, or None when there is none to adopt.  A build that
        failed (``error``) is not adopted: the plain search serves on."""
        b = self._build
        if b is None or b is self._adopted or self._grid is None or b.grid is not self._grid[1]:
            return None
        b.wait()
        self._adopted = b
        if b.error is None:
            self._tables_for = b.grid
        return b

    def plan(self, world: WorldMap, start: Point, goal: Point, overlay: np.ndarray | None = None) -> list[Point]:
        grid = self.with_overlay(self.grid(world), overlay)
        s_cell, g_cell = grid.cell_of(*start), grid.cell_of(*goal)
        free_start = nearest_free(grid.blocked, s_cell)
        if free_start is None:
            raise Occupied(f"start ({start[0]:.2f}, {start[1]:.2f}) is enclosed by obstacles")
        h, w = grid.blocked.shape
        if not (0 <= g_cell[0] < h and 0 <= g_cell[1] < w) or grid.blocked[g_cell]:
            raise Occupied(f"goal ({goal[0]:.2f}, {goal[1]:.2f}) is within {self.inflate_m:g} m of an obstacle "
                           f"or outside the map")
        base = self.grid(world)
        path = self.search.search(grid, free_start, g_cell, heuristic_grid=base, tables=self._tables_for is base)
        self.last_expansions = path.expansions
        kept = shortcut(path.cells, grid.blocked)
        route = [grid.centre_of(c) for c in kept[1:-1]] + [goal]
        return route


def astar_route(landmarks: int = 0, **options: float) -> GridRoutePlanner:
    return GridRoutePlanner(AStar(), **options)   # the baseline: octile only


def jump_point_route(landmarks: int = 0, **options: float) -> GridRoutePlanner:
    return GridRoutePlanner(JumpPoint(landmarks=int(landmarks), table=True), **options)


def dstar_lite_route(landmarks: int = 0, **options: float) -> GridRoutePlanner:
    """Re-plans repair the last search (D* Lite) instead of starting over."""
    return GridRoutePlanner(GRID_PLANNERS["dstar_lite"](), **options)


__all__ = ["GridRoutePlanner", "TableBuild", "astar_route", "dstar_lite_route", "jump_point_route", "world_grid"]
