"""Robots seen from above: ArUco markers (OpenCV's aruco, DICT_4X4_50) in a drone frame.

Each robot carries one marker on top, its top edge toward the robot's forward direction.
`detect_markers` finds them in a frame (pixels); `locate` turns a sighting into a world
position and heading with a standard deviation from the detection geometry: the corner
noise (about half a pixel, more for small markers) over the ground sample distance, plus
the uncertainty of where the frame itself is placed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

ARUCO_DICT = cv2.aruco.DICT_4X4_50
CORNER_STD_PX = 0.5            # 1-sigma of a detected corner on a marker of SMALL_MARKER_PX or more
SMALL_MARKER_PX = 16.0         # below this side length the corner noise grows in proportion


@dataclass(frozen=True)
class MarkerSighting:
    """A marker in image pixels: corners TL, TR, BR, BL as printed (TL-TR is the robot's front edge)."""

    marker_id: int
    corners_px: np.ndarray     # (4, 2)

    @property
    def centre_px(self) -> np.ndarray:
        return self.corners_px.mean(axis=0)

    @property
    def side_px(self) -> float:
        c = self.corners_px
        return float(np.mean(np.hypot(*(np.roll(c, -1, axis=0) - c).T)))


@dataclass(frozen=True)
class RobotFix:
    """A robot located from above: world ENU position and heading, 1-sigma errors."""

    marker_id: int
    x_m: float
    y_m: float
    std_m: float
    yaw_rad: float
    yaw_std_rad: float


@lru_cache(maxsize=1)
def _detector() -> cv2.aruco.ArucoDetector:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.minMarkerPerimeterRate = 0.01   # markers of about 10 px a side: a robot seen from 30 m
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(ARUCO_DICT), params)


def detect_markers(image: np.ndarray) -> list[MarkerSighting]:
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    corners, ids, _ = _detector().detectMarkers(gray)
    if ids is None:
        return []
    return [MarkerSighting(int(i), c.reshape(4, 2).astype(np.float64)) for i, c in zip(ids.ravel(), corners)]


def locate(s: MarkerSighting, image_to_world: np.ndarray, placement_std_m: float,
           frame_centre_m: tuple[float, float] | None = None, rotation_std_rad: float = 0.0) -> RobotFix:
    """World fix of a sighting, given the frame's 3x3 homography image pixel -> world (x, y) on the ground.

    The error combines the detection (corner noise over the ground sample distance), the frame's
    placement (``placement_std_m``) and its heading and tilt error acting over the marker's distance
    from the frame's centre on the ground (``rotation_std_rad``)."""
    c = s.centre_px
    front = 0.5 * (s.corners_px[0] + s.corners_px[1])
    pts = np.array([c, front, c + (1.0, 0.0)])
    w = np.column_stack([pts, np.ones(3)]) @ image_to_world.T
    w = w[:, :2] / w[:, 2:3]
    gsd = float(np.hypot(*(w[2] - w[0])))          # metres per pixel at the marker
    side = s.side_px
    corner_std = CORNER_STD_PX * max(1.0, SMALL_MARKER_PX / max(side, 1e-6))
    centre_std_m = corner_std / 2.0 * gsd          # the mean of four corners
    yaw = math.atan2(w[1, 1] - w[0, 1], w[1, 0] - w[0, 0])
    yaw_std = math.atan2(corner_std, side / 2.0)
    lever = 0.0 if frame_centre_m is None else math.dist(frame_centre_m, (w[0, 0], w[0, 1]))
    std = math.sqrt(centre_std_m ** 2 + placement_std_m ** 2 + (lever * rotation_std_rad) ** 2)
    return RobotFix(s.marker_id, float(w[0, 0]), float(w[0, 1]), std, yaw, math.hypot(yaw_std, rotation_std_rad))


def robot_mask(shape: tuple[int, int], sightings: list[MarkerSighting], scale: float, radius_factor: float) -> np.ndarray:
    """A 0/1 float mask of an image of ``shape`` (scaled by ``scale`` from the frame) with each robot's
    disc (``radius_factor`` times the marker side) removed: robots move and must not enter the mosaic."""
    mask = np.ones(shape, np.float32)
    for s in sightings:
        cx, cy = (s.centre_px + 0.5) * scale - 0.5
        cv2.circle(mask, (int(round(cx)), int(round(cy))), int(math.ceil(s.side_px * scale * radius_factor)), 0.0, -1)
    return mask
