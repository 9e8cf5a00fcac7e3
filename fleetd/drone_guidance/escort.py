"""The escort behaviour: where the drone holds station over the group (pure).

The drone hovers ahead of the group's centroid along the leader's direction of travel,
``lead_m`` ahead, high enough that its nadir footprint covers every robot and the next
``lookahead_m`` of the leader's route (with a margin), within [min_alt_m, max_alt_m].
It faces the direction of travel, so the image's up axis looks ahead.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from fleetd.perception.camera_model import CameraModel


@dataclass(frozen=True)
class EscortParams:
    lead_m: float = 4.0
    lookahead_m: float = 12.0
    margin_m: float = 3.0
    min_alt_m: float = 15.0
    max_alt_m: float = 60.0


@dataclass(frozen=True)
class EscortTarget:
    x_m: float
    y_m: float
    alt_m: float
    yaw_rad: float


def escort_target(robots: list[tuple[float, float]], heading_rad: float, camera: CameraModel,
                  p: EscortParams = EscortParams()) -> EscortTarget:
    if not robots:
        raise ValueError("no robots to escort")
    cx = sum(x for x, _ in robots) / len(robots)
    cy = sum(y for _, y in robots) / len(robots)
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    tx, ty = cx + p.lead_m * c, cy + p.lead_m * s
    # What must be in view, in the drone's frame (forward along the heading, left across it).
    leader_ahead = (cx + (p.lead_m + p.lookahead_m) * c, cy + (p.lead_m + p.lookahead_m) * s)
    half_fwd = half_left = 0.0
    for x, y in list(robots) + [leader_ahead]:
        dx, dy = x - tx, y - ty
        half_fwd = max(half_fwd, abs(dx * c + dy * s))
        half_left = max(half_left, abs(-dx * s + dy * c))
    # The image's x axis runs across the heading (left-right), its y axis along it.
    alt = camera.altitude_to_cover(half_left + p.margin_m, half_fwd + p.margin_m)
    return EscortTarget(tx, ty, min(p.max_alt_m, max(p.min_alt_m, alt)), heading_rad)


def hold_altitude(current_m: float | None, needed_m: float, band_m: float = 5.0) -> float:
    """Constant altitude while the view allows: climb at once when ``needed_m`` is higher,
    come down only when it is more than ``band_m`` lower."""
    if current_m is None or needed_m > current_m or needed_m < current_m - band_m:
        return needed_m
    return current_m
