"""The drone camera's pinhole model and ground footprint (pure).

Intrinsics in pixels (fx, fy, cx, cy) for an image of width x height; the camera looks
straight down (nadir) from height ``alt_m`` above flat ground.  Shared by the survey
planner, the escort behaviour and the simulated camera.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class CameraModel:
    width_px: int = 1280
    height_px: int = 960
    fx_px: float = 1000.0
    fy_px: float = 1000.0
    cx_px: float | None = None
    cy_px: float | None = None

    def __post_init__(self) -> None:
        if self.width_px <= 0 or self.height_px <= 0 or self.fx_px <= 0 or self.fy_px <= 0:
            raise ValueError("camera sizes and focal lengths must be positive")

    @property
    def cx(self) -> float:
        return self.cx_px if self.cx_px is not None else (self.width_px - 1) / 2.0

    @property
    def cy(self) -> float:
        return self.cy_px if self.cy_px is not None else (self.height_px - 1) / 2.0

    @property
    def hfov_rad(self) -> float:
        return 2.0 * math.atan(self.width_px / (2.0 * self.fx_px))

    @property
    def vfov_rad(self) -> float:
        return 2.0 * math.atan(self.height_px / (2.0 * self.fy_px))

    def footprint_m(self, alt_m: float) -> tuple[float, float]:
        """Ground width (across the image's x axis) and height covered from ``alt_m``, nadir."""
        return alt_m * self.width_px / self.fx_px, alt_m * self.height_px / self.fy_px

    def ground_sample_m(self, alt_m: float) -> float:
        """Metres of ground per pixel at the image centre."""
        return alt_m / self.fx_px

    def altitude_to_cover(self, half_width_m: float, half_height_m: float) -> float:
        """The lowest nadir altitude whose footprint covers a centred box of these half sizes."""
        return max(2.0 * half_width_m * self.fx_px / self.width_px, 2.0 * half_height_m * self.fy_px / self.height_px)
