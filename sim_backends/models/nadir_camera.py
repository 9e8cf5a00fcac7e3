"""The simulated nadir camera: frames rendered from the drone's actual pose (OpenCV).

The ground is a seeded procedural texture over the world's bounds with the active
obstacles drawn on it; each frame warps it through the plane-to-image homography of the
camera's pose (a pinhole looking straight down, image "up" = the drone's forward, with
the drone's small roll and pitch and an optional attitude jitter), then draws every
robot as a disc carrying its ArUco marker (DICT_4X4_50, id = the robot's marker id),
warped crisply at image resolution.  Exposure changes and sensor noise are applied last;
with ``noise = 0`` and no jitter the render is exact, which the tests use.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from fleetd.perception.camera_model import CameraModel, CameraPose, ground_homography, project

ARUCO_DICT = cv2.aruco.DICT_4X4_50


@dataclass(frozen=True)
class RobotMark:
    x: float
    y: float
    yaw: float
    radius_m: float
    marker_id: int


class GroundTexture:
    """The static ground: a random texture at ``m_per_px`` over the bounds, drawn from ``rng``."""

    def __init__(self, bounds: tuple[float, float, float, float], m_per_px: float, rng: np.random.Generator):
        x0, y0, x1, y1 = bounds
        self.bounds, self.res = bounds, m_per_px
        w, h = int(math.ceil((x1 - x0) / m_per_px)), int(math.ceil((y1 - y0) / m_per_px))
        base = np.empty((h, w, 3), np.float32)
        base[:] = (70, 120, 95)      # BGR: dry grass
        blobs = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 12)
        blobs = blobs / (np.abs(blobs).max() + 1e-9)
        fine = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 1.5)
        fine = fine / (np.abs(fine).max() + 1e-9)
        base += blobs[..., None] * np.array([25, 40, 30], np.float32) + fine[..., None] * 18
        self.image = np.clip(base, 0, 255).astype(np.uint8)
        # texture pixel (col, row, 1) -> world (x, y, 1); row 0 is the north edge
        self.to_world = np.array([[m_per_px, 0.0, x0 + m_per_px / 2], [0.0, -m_per_px, y1 - m_per_px / 2],
                                  [0.0, 0.0, 1.0]])

    def world_to_px(self, pts: np.ndarray) -> np.ndarray:
        x0, _, _, y1 = self.bounds
        return np.column_stack([(pts[:, 0] - x0) / self.res - 0.5, (y1 - pts[:, 1]) / self.res - 0.5])

    def with_obstacles(self, polygons: list[np.ndarray]) -> np.ndarray:
        img = self.image.copy()
        for poly in polygons:
            px = np.round(self.world_to_px(poly) * 16).astype(np.int32)
            cv2.fillPoly(img, [px], (55, 60, 70), lineType=cv2.LINE_AA, shift=4)
            cv2.polylines(img, [px], True, (35, 35, 40), 2, lineType=cv2.LINE_AA, shift=4)
        return img


class NadirCamera:
    def __init__(self, cam: CameraModel, texture: GroundTexture, marker_size_m: float = 0.4, noise_std: float = 0.0,
                 jitter_rad: float = 0.0):
        self.cam, self.texture = cam, texture
        self.marker_size_m, self.noise_std, self.jitter_rad = marker_size_m, noise_std, jitter_rad
        self._dict = cv2.aruco.getPredefinedDictionary(ARUCO_DICT)
        self._markers: dict[int, np.ndarray] = {}

    def _marker(self, marker_id: int) -> np.ndarray:
        m = self._markers.get(marker_id)
        if m is None:
            # A white quiet zone of one cell around the 6x6-cell marker, so it stays detectable on any ground.
            inner = cv2.aruco.generateImageMarker(self._dict, marker_id, 120)
            m = cv2.copyMakeBorder(inner, 20, 20, 20, 20, cv2.BORDER_CONSTANT, value=255)
            self._markers[marker_id] = m = cv2.cvtColor(m, cv2.COLOR_GRAY2BGR)
        return m

    def render(self, pose: CameraPose, ground: np.ndarray, robots: list[RobotMark], rng: np.random.Generator,
               exposure: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """The frame (H x W x 3, BGR, uint8) and the ground-to-image homography actually used."""
        if self.jitter_rad > 0:
            pose = CameraPose(pose.x, pose.y, pose.z, pose.yaw, pose.roll + rng.normal(0, self.jitter_rad),
                              pose.pitch + rng.normal(0, self.jitter_rad))
        h = ground_homography(self.cam, pose)
        size = (self.cam.width_px, self.cam.height_px)
        frame = cv2.warpPerspective(ground, h @ self.texture.to_world, size, flags=cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_CONSTANT, borderValue=(40, 40, 40))
        for r in robots:
            self._draw_robot(frame, h, r)
        if exposure != 1.0 or self.noise_std > 0:
            f = frame.astype(np.float32) * exposure
            if self.noise_std > 0:
                f += rng.normal(0.0, self.noise_std, f.shape).astype(np.float32)
            frame = np.clip(f, 0, 255).astype(np.uint8)
        return frame, h

    def _draw_robot(self, frame: np.ndarray, h: np.ndarray, r: RobotMark) -> None:
        circle = np.array([(r.x + r.radius_m * 1.25 * math.cos(a), r.y + r.radius_m * 1.25 * math.sin(a))
                           for a in np.linspace(0, 2 * math.pi, 32, endpoint=False)])
        px = np.round(project(h, circle) * 16).astype(np.int32)
        cv2.fillPoly(frame, [px], (150, 150, 150), lineType=cv2.LINE_AA, shift=4)
        # The marker's corners in the world: its top edge faces the robot's forward direction.
        half = self.marker_size_m / 2
        c, s = math.cos(r.yaw), math.sin(r.yaw)
        local = [(half, half), (half, -half), (-half, -half), (-half, half)]   # TL, TR, BR, BL seen from above
        corners = np.array([(r.x + c * fx - s * fy, r.y + s * fx + c * fy) for fx, fy in local])
        img_corners = project(h, corners).astype(np.float32)
        marker = self._marker(r.marker_id)
        n = marker.shape[0] - 1
        # Warp only into the marker's bounding box: a full-frame warp per robot would cost ~10 ms each.
        x0, y0 = np.floor(img_corners.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(img_corners.max(axis=0)).astype(int) + 2
        x0, y0 = max(x0, 0), max(y0, 0)
        x1, y1 = min(x1, frame.shape[1]), min(y1, frame.shape[0])
        if x1 <= x0 or y1 <= y0:
            return
        src = np.array([[0, 0], [n, 0], [n, n], [0, n]], np.float32)
        warp = cv2.getPerspectiveTransform(src, img_corners - np.array([x0, y0], np.float32))
        size = (x1 - x0, y1 - y0)
        patch = cv2.warpPerspective(marker, warp, size, flags=cv2.INTER_LINEAR)
        mask = cv2.warpPerspective(np.full(marker.shape[:2], 255, np.uint8), warp, size, flags=cv2.INTER_LINEAR)
        m = (mask.astype(np.float32) / 255.0)[..., None]
        roi = frame[y0:y1, x0:x1]
        roi[:] = (patch * m + roi * (1.0 - m)).astype(np.uint8)
