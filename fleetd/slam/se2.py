"""Rigid motions of the plane, SE(2), as (x, y, yaw) triples: metres and radians.

``compose(a, b)`` is the pose b given in a's frame put in a's parent frame (a ⊕ b);
``between(a, b)`` is b seen from a (a⁻¹ ⊕ b), so ``compose(a, between(a, b)) == b``.
"""
from __future__ import annotations

import math

import numpy as np

Pose2 = tuple[float, float, float]


def wrap(a: float) -> float:
    """``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def compose(a: Pose2, b: Pose2) -> Pose2:
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap(a[2] + b[2]))


def between(a: Pose2, b: Pose2) -> Pose2:
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return (c * dx + s * dy, -s * dx + c * dy, wrap(b[2] - a[2]))


def transform_points(pose: Pose2, points: np.ndarray) -> np.ndarray:
    """Points (n x 2) given in ``pose``'s frame, in its parent frame."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    out = np.empty_like(points, dtype=float)
    out[:, 0] = pose[0] + c * points[:, 0] - s * points[:, 1]
    out[:, 1] = pose[1] + s * points[:, 0] + c * points[:, 1]
    return out
