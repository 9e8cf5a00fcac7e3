"""`GlobalPlanner`: from the leader's position to a goal, a route of waypoints (world frame, m).

The first implementation, ``straight_line``, returns the goal itself: the leader drives
straight at it.  Grid planners (A*, the constrained A* of S6) plug in under new names.
"""
from __future__ import annotations

from typing import Callable, Protocol

from fleetd.mapping.world_map import WorldMap

Point = tuple[float, float]


class NoPath(Exception):
    """No route from start to goal on the current map."""


class GlobalPlanner(Protocol):
    name: str

    def plan(self, world: WorldMap, start: Point, goal: Point) -> list[Point]:
        """Waypoints after ``start``, ending at ``goal``; raises `NoPath`."""
        ...


class StraightLinePlanner:
    name = "straight_line"

    def plan(self, world: WorldMap, start: Point, goal: Point) -> list[Point]:
        return [goal]


PLANNERS: dict[str, Callable[[], GlobalPlanner]] = {"straight_line": StraightLinePlanner}


def make_planner(name: str) -> GlobalPlanner:
    try:
        return PLANNERS[name]()
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}") from None
