"""`WorldMap`: the station's current knowledge of the terrain (bounds and obstacle polygons).

It validates operator goals.  Today it is the prior map from config; the drone mosaic
(issue: global map) and the leader's lidar layer will feed it.
"""
from __future__ import annotations

from dataclasses import dataclass

from fleetd.mapping.polygon import Polygon


class GoalRejected(ValueError):
    """A goal the station cannot accept; ``index`` is its position in the request."""

    def __init__(self, index: int, point: tuple[float, float], why: str):
        super().__init__(f"goal {index} at ({point[0]:g}, {point[1]:g}) {why}")
        self.index = index
        self.point = point
        self.why = why


@dataclass(frozen=True)
class Obstacle:
    name: str
    polygon: Polygon


@dataclass(frozen=True)
class WorldMap:
    x_min: float
    y_min: float
    x_max: float
    y_max: float
    obstacles: tuple[Obstacle, ...] = ()

    def inside_bounds(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (self.x_min + margin <= x <= self.x_max - margin) and (self.y_min + margin <= y <= self.y_max - margin)

    def check_goal(self, index: int, x: float, y: float, clearance_m: float) -> None:
        """Raise `GoalRejected` if (x, y) is outside the world or within ``clearance_m`` of an obstacle."""
        if not self.inside_bounds(x, y, clearance_m):
            raise GoalRejected(index, (x, y), f"is outside the world [{self.x_min:g}, {self.x_max:g}] x "
                                              f"[{self.y_min:g}, {self.y_max:g}] (with {clearance_m:g} m margin)")
        for ob in self.obstacles:
            d = ob.polygon.distance(x, y)
            if d <= clearance_m:
                where = "inside" if d == 0.0 else f"{d:.2f} m from"
                raise GoalRejected(index, (x, y), f"is {where} obstacle '{ob.name}' (clearance {clearance_m:g} m)")
