"""The drone camera's pinhole model, its pose, and the ground-plane homography (pure).

Intrinsics in pixels (fx, fy, cx, cy) for an image of width x height; the camera looks
straight down (nadir) from height ``alt_m`` above flat ground, image "up" along the
drone's forward axis, tilted by the drone's small roll and pitch.  Shared by the survey
planner, the escort behaviour, the mosaic and the simulated camera.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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

    @property
    def k(self) -> np.ndarray:
        """The 3x3 intrinsic matrix."""
        return np.array([[self.fx_px, 0.0, self.cx], [0.0, self.fy_px, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CameraPose:
    """The camera centre (world ENU, metres; ``z`` above the ground) and the drone's attitude (radians)."""

    x: float
    y: float
    z: float
    yaw: float
    roll: float = 0.0
    pitch: float = 0.0


def camera_rotation(pose: CameraPose) -> np.ndarray:
    """World -> camera rotation: rows are the camera's x (image right), y (image down), z (view) axes."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    right = np.array([s, -c, 0.0])
    down = np.array([-c, -s, 0.0])
    view = np.array([0.0, 0.0, -1.0])
    base = np.vstack([right, down, view])
    # Small roll (about the forward axis) and pitch (about the right axis), in the camera frame.
    cr, sr, cp, sp = math.cos(pose.roll), math.sin(pose.roll), math.cos(pose.pitch), math.sin(pose.pitch)
    roll = np.array([[cr, 0.0, -sr], [0.0, 1.0, 0.0], [sr, 0.0, cr]])
    pitch = np.array([[1.0, 0.0, 0.0], [0.0, cp, sp], [0.0, -sp, cp]])
    return pitch @ roll @ base


def ground_homography(cam: CameraModel, pose: CameraPose) -> np.ndarray:
    """3x3 homography from ground-plane world points (x, y, 1) to image pixels."""
    r = camera_rotation(pose)
    t = -r @ np.array([pose.x, pose.y, pose.z])
    return cam.k @ np.column_stack([r[:, 0], r[:, 1], t])


def project(h: np.ndarray, points_xy: np.ndarray) -> np.ndarray:
    """Apply a 3x3 homography to (N, 2) points."""
    pts = np.column_stack([points_xy, np.ones(len(points_xy))]) @ h.T
    return pts[:, :2] / pts[:, 2:3]
