"""Obstacle polygons in the world frame (metres): containment, distance, edges.

A polygon is a simple polygon given by its vertices in order (either orientation); the
last vertex connects back to the first.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Polygon:
    vertices: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if len(self.vertices) < 3:
            raise ValueError(f"a polygon needs at least 3 vertices, got {len(self.vertices)}")
        v = np.asarray(self.vertices, dtype=float)
        if v.shape[1] != 2 or not np.all(np.isfinite(v)):
            raise ValueError("polygon vertices must be finite (x, y) pairs")
        area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
        if abs(area2) < 1e-12:
            raise ValueError("polygon has zero area")

    @cached_property
    def array(self) -> np.ndarray:
        a = np.asarray(self.vertices, dtype=float)
        a.setflags(write=False)
        return a

    @cached_property
    def _edges(self) -> np.ndarray:
        v = self.array
        e = np.hstack([v, np.roll(v, -1, axis=0)])
        e.setflags(write=False)
        return e

    def edges(self) -> np.ndarray:
        """(N, 4) array of edges ``x0, y0, x1, y1`` (read-only)."""
        return self._edges

    def near(self, x: float, y: float, margin: float) -> bool:
        """Cheap test: is (x, y) within ``margin`` of the bounding box?"""
        x0, y0, x1, y1 = self.bounding_box()
        return x0 - margin <= x <= x1 + margin and y0 - margin <= y <= y1 + margin

    def contains(self, x: float, y: float) -> bool:
        """Even-odd rule; points on the boundary count as inside."""
        if self.distance_to_boundary(x, y) < 1e-9:
            return True
        e = self._edges
        x0, y0, x1, y1 = e[:, 0], e[:, 1], e[:, 2], e[:, 3]
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        return bool(np.count_nonzero(crosses & (x < x_at)) % 2)

    def distance_to_boundary(self, x: float, y: float) -> float:
        e = self.edges()
        return float(np.min(point_segment_distance(x, y, e)))

    def distance(self, x: float, y: float) -> float:
        """0 inside, else the distance to the nearest edge."""
        return 0.0 if self.contains(x, y) else self.distance_to_boundary(x, y)

    def bounding_box(self) -> tuple[float, float, float, float]:
        return self._bbox

    @cached_property
    def _bbox(self) -> tuple[float, float, float, float]:
        v = self.array
        return float(v[:, 0].min()), float(v[:, 1].min()), float(v[:, 0].max()), float(v[:, 1].max())


def point_segment_distance(x: float, y: float, segments: np.ndarray) -> np.ndarray:
    """Distances from (x, y) to each segment of an (N, 4) array."""
    ax, ay, bx, by = segments[:, 0], segments[:, 1], segments[:, 2], segments[:, 3]
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(length2 > 0, ((x - ax) * dx + (y - ay) * dy) / length2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.hypot(ax + t * dx - x, ay + t * dy - y)
