"""Frames from the bus (``fleet/<f>/drone/<id>/frame``): JPEG plus the pose at capture."""
from __future__ import annotations

import threading
import time
from collections import deque

import cv2
import numpy as np
import zenoh

from agents.transport.bus import Bus
from agents.wire.codec import WireError
from agents.wire.frame import unpack_frame
from agents.wire.keys import FleetKeys
from fleetd.perception.camera_model import CameraModel
from fleetd.frames import Frame


class BusFrameSource:
    """Keeps the newest ``keep`` frames (undecoded); a reader slower than the camera skips the older ones."""

    def __init__(self, bus: Bus, drone_id: str = "*", keep: int = 4, tap=None):
        """``tap(key, payload)``: each frame's bytes as they arrive (the recorder's)."""
        self._bus = bus
        self._tap = tap
        self._pending: deque[tuple[str, bytes]] = deque(maxlen=keep)
        self._ready = threading.Condition()
        self._sub = bus.session.declare_subscriber(FleetKeys(bus.cfg.fleet).drone_frame(drone_id), self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        if self._tap is not None:
            self._tap(key, payload)
        with self._ready:
            self._pending.append((key, payload))
            self._ready.notify()

    def next_frame(self, timeout_s: float) -> Frame | None:
        deadline = time.monotonic() + timeout_s
        while True:
            with self._ready:
                while not self._pending:
                    left = deadline - time.monotonic()
                    if left <= 0 or not self._ready.wait(left):
                        return None
                key, payload = self._pending.popleft()
            frame = self._decode(key, payload)
            if frame is not None:
                return frame

    def _decode(self, key: str, payload: bytes) -> Frame | None:
        try:
            h, jpeg = unpack_frame(payload)
        except WireError as exc:
            self._bus.drops.count(key, exc.reason, str(exc))
            return None
        image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            self._bus.drops.count(key, "malformed", "JPEG does not decode")
            return None
        i = h.intrinsics
        camera = CameraModel(i.width_px, i.height_px, i.fx_px, i.fy_px, i.cx_px, i.cy_px)
        return Frame(h.stamp_s, image, h.x_m, h.y_m, h.z_m, h.yaw_rad, h.roll_rad, h.pitch_rad, h.seq, camera, h.drone_id)

    def close(self) -> None:
        self._sub.undeclare()
