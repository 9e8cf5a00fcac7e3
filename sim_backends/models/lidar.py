"""2D lidar by ray casting against obstacle edges and other robots' discs (pure, vectorised)."""
from __future__ import annotations

import numpy as np


def cast_rays(origin: tuple[float, float], angles: np.ndarray, range_max: float,
              segments: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """Range along each world-frame angle to the first hit, +inf where nothing is within range.

    ``segments``: (N, 4) edges ``x0, y0, x1, y1``; ``discs``: (M, 3) circles ``cx, cy, r``.
    """
    ox, oy = origin
    dx, dy = np.cos(angles)[:, None], np.sin(angles)[:, None]
    best = np.full(angles.shape, np.inf)
    if len(segments):
        ax, ay = segments[:, 0][None, :], segments[:, 1][None, :]
        ex, ey = (segments[:, 2] - segments[:, 0])[None, :], (segments[:, 3] - segments[:, 1])[None, :]
        denom = dx * ey - dy * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((ax - ox) * ey - (ay - oy) * ex) / denom      # along the ray
            u = ((ax - ox) * dy - (ay - oy) * dx) / denom      # along the segment
        hit = (np.abs(denom) > 1e-12) & (t >= 0) & (u >= 0) & (u <= 1)
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))
    if len(discs):
        cx, cy, r = discs[:, 0][None, :], discs[:, 1][None, :], discs[:, 2][None, :]
        fx, fy = ox - cx, oy - cy
        b = fx * dx + fy * dy
        c = fx * fx + fy * fy - r * r
        disc = b * b - c
        with np.errstate(invalid="ignore"):
            t = -b - np.sqrt(disc)
        hit = (disc >= 0) & (t >= 0)
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))
    best[best > range_max] = np.inf
    return best
