"""`CameraFeed`: the simulated drone camera as a sensor of the world, producing JPEG frames with headers."""
from __future__ import annotations

import math

import cv2
import numpy as np

from agents.wire.messages import CameraFrameHeader, CameraIntrinsics
from fleetd.perception.camera_model import CameraModel
from sim_backends.models.nadir_camera import CameraPose, GroundTexture, NadirCamera, RobotMark
from sim_backends.models.drone_dynamics import DroneState
from sim_backends.config.scenario import Scenario

TEXTURE_PAD_M = 30.0   # ground texture beyond the world's bounds, so a high frame is not black at the edges


class CameraFeed:
    def __init__(self, scenario: Scenario, rng: np.random.Generator, texture_rng: np.random.Generator):
        """``rng``: the frames' noise and jitter; ``texture_rng``: draws the ground's texture once."""
        spec = scenario.drone.camera
        self.spec = spec
        self.drone_id = scenario.drone.id
        # what the headers report is the drone's telemetry: the truth plus its constant errors
        self.telemetry_offset_m = scenario.drone.telemetry_offset_m
        self.telemetry_yaw_rad = math.radians(scenario.drone.telemetry_yaw_deg)
        self.model = CameraModel(spec.width_px, spec.height_px, spec.fx_px, spec.fy_px)
        x0, y0, x1, y1 = scenario.world.bounds_m
        p = TEXTURE_PAD_M
        self.texture = GroundTexture((x0 - p, y0 - p, x1 + p, y1 + p), spec.texture_m_per_px, texture_rng)
        self.camera = NadirCamera(self.model, self.texture, spec.marker_size_m, spec.noise_std, spec.jitter_rad)
        ids = scenario.marker_ids()
        self.markers = {r.id: (ids[r.id], r.radius_m) for r in scenario.robots}
        self.rng = rng
        self._ground: np.ndarray | None = None
        self._ground_key: tuple[str, ...] = ()
        self.seq = 0
        self.intrinsics = CameraIntrinsics(width_px=spec.width_px, height_px=spec.height_px, fx_px=spec.fx_px,
                                           fy_px=spec.fy_px, cx_px=self.model.cx, cy_px=self.model.cy)

    def frame(self, now: float, drone: DroneState, obstacles: list[tuple[str, np.ndarray]],
              robots: list[tuple[str, float, float, float]]) -> tuple[CameraFrameHeader, bytes]:
        """Render the view from ``drone``; ``robots`` are (id, x, y, yaw) in the world frame."""
        key = tuple(name for name, _ in obstacles)
        if self._ground is None or key != self._ground_key:   # re-draw the ground when an obstacle appears
            self._ground = self.texture.with_obstacles([poly for _, poly in obstacles])
            self._ground_key = key
        height = max(drone.z, 0.3)
        pose = CameraPose(drone.x, drone.y, height, drone.yaw, drone.roll, drone.pitch)
        marks = [RobotMark(x, y, yaw, self.markers[rid][1], self.markers[rid][0]) for rid, x, y, yaw in robots]
        exposure = float(max(0.3, 1.0 + self.rng.normal(0.0, self.spec.exposure_std)))
        image, _ = self.camera.render(pose, self._ground, marks, self.rng, exposure)
        ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self.spec.jpeg_quality])
        self.seq += 1
        ox, oy = self.telemetry_offset_m
        header = CameraFrameHeader(stamp_s=now, drone_id=self.drone_id, seq=self.seq, x_m=drone.x + ox,
                                   y_m=drone.y + oy, z_m=height, yaw_rad=drone.yaw + self.telemetry_yaw_rad,
                                   roll_rad=drone.roll, pitch_rad=drone.pitch, intrinsics=self.intrinsics)
        return header, jpeg.tobytes()
