"""`GlobalPlanner`: from the leader's position to a goal, a route of waypoints (world frame, m).

``straight_line`` returns the goal itself: the leader drives straight at it.  ``astar``,
``jump_point`` (the constrained A* of S6) and ``dstar_lite`` (incremental: a re-plan repairs
the previous search) search the world map rasterised into an inflated occupancy grid and
return the shortened route (`fleetd.planning.route`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

from fleetd.mapping.world_map import WorldMap
from fleetd.planning.grid_search import NoPath, PlanningError

Point = tuple[float, float]


class GlobalPlanner(Protocol):
    name: str

    def plan(self, world: WorldMap, start: Point, goal: Point, overlay=None) -> list[Point]:
        """Waypoints after ``start``, ending at ``goal``; raises a `PlanningError` (e.g. `NoPath`).
        ``overlay`` (grid planners) blocks further cells of the planning grid (the lidar's layer)."""
        ...


@dataclass(frozen=True)
class PlanInfo:
    """The station's last global plan: when (s), to where, and how it went (the route itself is
    `fleetd.station.route.LeaderRoute.waypoints`)."""

    planner: str
    stamp_s: float = 0.0
    goal: Point | None = None
    error: str | None = None
    planning_ms: float | None = None
    count: int = 0
    expansions: int | None = None


class StraightLinePlanner:
    name = "straight_line"

    def __init__(self, **_options: float):
        pass

    def plan(self, world: WorldMap, start: Point, goal: Point, overlay=None) -> list[Point]:
        return [goal]


def _astar(**options: float) -> GlobalPlanner:
    from fleetd.planning.route import astar_route

    return astar_route(**options)


def _jump_point(**options: float) -> GlobalPlanner:
    from fleetd.planning.route import jump_point_route

    return jump_point_route(**options)


def _dstar_lite(**options: float) -> GlobalPlanner:
    from fleetd.planning.route import dstar_lite_route

    return dstar_lite_route(**options)


PLANNERS: dict[str, Callable[..., GlobalPlanner]] = {"straight_line": StraightLinePlanner, "astar": _astar,
                                                    "jump_point": _jump_point, "dstar_lite": _dstar_lite}
__all__ = ["PLANNERS", "GlobalPlanner", "NoPath", "PlanningError", "StraightLinePlanner", "make_planner"]


def make_planner(name: str, **options: float) -> GlobalPlanner:
    """``options``: ``res_m``, ``inflate_m``, ``landmarks`` (jump_point) for the grid planners."""
    try:
        return PLANNERS[name](**options)
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}") from None
