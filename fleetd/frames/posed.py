"""Frames from a camera that sends no pose (a video stream), posed by the drone's telemetry on arrival.

The drone's latest position, altitude and yaw from the MAVLink link are attached to each
frame with the configured intrinsics.  The stream's latency is not compensated: at 5 m/s
and 100 ms of latency the prior is 0.5 m off, which registration against the mosaic
corrects (``mapping.max_correction_m``).  Frames while the link has no position pass
through without a pose (the map builder chains them or refuses them).
"""
from __future__ import annotations

import dataclasses
import math

from fleetd.drone import DroneLink
from fleetd.perception.camera_model import CameraModel
from fleetd.frames import Frame, FrameSource


class TelemetryPosedSource:
    def __init__(self, inner: FrameSource, link: DroneLink, camera: CameraModel, drone_id: str = "drone"):
        self.inner, self.link, self.camera, self.drone_id = inner, link, camera, drone_id

    def next_frame(self, timeout_s: float) -> Frame | None:
        frame = self.inner.next_frame(timeout_s)
        if frame is None:
            return None
        t = self.link.telemetry()
        if t is None or not all(math.isfinite(v) for v in (t.x_m, t.y_m, t.alt_m, t.yaw_rad)):
            return dataclasses.replace(frame, camera=self.camera, source=self.drone_id)
        return dataclasses.replace(frame, x_m=t.x_m, y_m=t.y_m, alt_m=t.alt_m, yaw_rad=t.yaw_rad, camera=self.camera,
                                   source=self.drone_id)

    def close(self) -> None:
        self.inner.close()
