"""Planar pose arithmetic shared by the agent's algorithms (metres, radians, world frame)."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Pose:
    x: float
    y: float
    yaw: float

    def compose(self, dx: float, dy: float) -> tuple[float, float]:
        """The world position of the point (dx, dy) given in this pose's frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.x + c * dx - s * dy, self.y + s * dx + c * dy

    def distance_to(self, x: float, y: float) -> float:
        return math.hypot(x - self.x, y - self.y)


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
