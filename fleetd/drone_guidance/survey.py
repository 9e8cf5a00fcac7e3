"""The survey pattern: a lawnmower over an area at constant altitude (pure).

Lines run along ``heading_rad`` (ENU) — by default along the area's longer side — and
are spaced so that neighbouring image strips overlap by ``side_overlap``: spacing =
footprint width * (1 - side_overlap), with the camera's x axis across the lines.
Each line is clipped to the area polygon (its outermost crossings, so a concave area is
flown over its hull) and flown in alternating directions.  Photos every footprint height
* (1 - front_overlap) give the front overlap; the returned `trigger_spacing_m` says how far.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fleetd.perception.camera_model import CameraModel


@dataclass(frozen=True)
class Survey:
    waypoints: list[tuple[float, float, float]]   # x_m, y_m, alt_m, in flight order
    line_spacing_m: float
    trigger_spacing_m: float
    heading_rad: float


MAX_LINES = 200      # a survey of more lines is refused before it is built (400 waypoints: an autopilot's mission fits it)


def lawnmower(area: list[tuple[float, float]], alt_m: float, camera: CameraModel, side_overlap: float = 0.6,
              front_overlap: float = 0.7, heading_rad: float | None = None, margin_m: float = 0.0,
              max_lines: int = MAX_LINES) -> Survey:
    """The survey; ValueError (saying why) for a bad area or one needing more than ``max_lines`` lines."""
    if len(area) < 3:
        raise ValueError("a survey area needs at least 3 corners")
    if not (0.0 <= side_overlap < 1.0 and 0.0 <= front_overlap < 1.0):
        raise ValueError("overlaps must be in [0, 1)")
    if alt_m <= 0:
        raise ValueError("survey altitude must be > 0")
    pts = np.asarray(area, dtype=float)
    if heading_rad is None:
        heading_rad = _long_axis(pts)
    width, height = camera.footprint_m(alt_m)
    spacing = width * (1.0 - side_overlap)
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    # Into the survey frame: u along the lines, v across them.
    u = pts[:, 0] * c + pts[:, 1] * s
    v = -pts[:, 0] * s + pts[:, 1] * c
    v_lo, v_hi = v.min() + spacing / 2 - margin_m, v.max() - spacing / 2 + margin_m
    lines_needed = (v_hi - v_lo) / spacing + 1 if v_hi > v_lo else 1
    if not math.isfinite(lines_needed) or lines_needed > max_lines:
        raise ValueError(f"the area is {v.max() - v.min():.0f} m across its lines: {lines_needed:.0f} lines "
                         f"{spacing:.1f} m apart at {alt_m:g} m, more than the {max_lines} a survey may have; "
                         f"survey a smaller area, or fly higher")
    n_lines = max(1, int(math.ceil((v_hi - v_lo) / spacing - 1e-9)) + 1) if v_hi > v_lo else 1
    vs = np.linspace(v_lo, v_hi, n_lines) if n_lines > 1 else np.array([(v.min() + v.max()) / 2])
    waypoints = []
    for k, vk in enumerate(vs):
        span = _crossings(u, v, vk)
        if span is None:
            continue
        a, b = span[0] - margin_m, span[1] + margin_m
        if k % 2:
            a, b = b, a
        for uu in (a, b):
            waypoints.append((uu * c - vk * s, uu * s + vk * c, alt_m))
    return Survey(waypoints, spacing, height * (1.0 - front_overlap), heading_rad)


def _long_axis(pts: np.ndarray) -> float:
    edges = np.roll(pts, -1, axis=0) - pts
    longest = edges[np.argmax(np.hypot(edges[:, 0], edges[:, 1]))]
    return math.atan2(longest[1], longest[0])


def _crossings(u: np.ndarray, v: np.ndarray, vk: float) -> tuple[float, float] | None:
    """The lowest and highest u where the line v = vk crosses the polygon's edges."""
    hits = []
    n = len(u)
    for i in range(n):
        j = (i + 1) % n
        v0, v1 = v[i], v[j]
        if (v0 <= vk <= v1) or (v1 <= vk <= v0):
            if abs(v1 - v0) < 1e-12:
                hits += [u[i], u[j]]
            else:
                hits.append(u[i] + (vk - v0) * (u[j] - u[i]) / (v1 - v0))
    return (min(hits), max(hits)) if hits else None
