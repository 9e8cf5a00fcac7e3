"""Georeferencing the mosaic: the transform from the mosaic's plane to the world (ENU metres).

Each placed frame is pulled toward its telemetry pose as it is blended (`MapBuilder`), but
the first frames of a mosaic carry their telemetry error into it.  Every placed frame is
also a measurement of that error: its centre in the mosaic's plane against where the
drone's reported pose puts it.  The fit is their mean difference, a translation, so its
error falls as 1/sqrt(frames) instead of staying at one frame's telemetry error.
(Heading is left to the per-frame pull: a rotation fitted about a far-away centroid
amplified the heading noise in trials.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Rigid2D:
    """world = R(theta) @ plane + (tx, ty)."""

    theta_rad: float = 0.0
    tx_m: float = 0.0
    ty_m: float = 0.0

    def matrix(self) -> np.ndarray:
        c, s = math.cos(self.theta_rad), math.sin(self.theta_rad)
        return np.array([[c, -s, self.tx_m], [s, c, self.ty_m], [0.0, 0.0, 1.0]])

    def inverse_matrix(self) -> np.ndarray:
        return np.linalg.inv(self.matrix())


@dataclass
class GeoreferenceFit:
    """Accumulates (plane, world) pairs of frame centres; `transform` is the current fit."""

    sum_dx: float = 0.0
    sum_dy: float = 0.0
    count: int = 0

    def add(self, plane_xy: tuple[float, float], world_xy: tuple[float, float]) -> None:
        self.sum_dx += world_xy[0] - plane_xy[0]
        self.sum_dy += world_xy[1] - plane_xy[1]
        self.count += 1

    def transform(self) -> Rigid2D:
        if not self.count:
            return Rigid2D()
        return Rigid2D(0.0, self.sum_dx / self.count, self.sum_dy / self.count)
