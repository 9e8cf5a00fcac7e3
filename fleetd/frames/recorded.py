"""Frames from a recording (`fleetd.recording`): the drone frames fleetd kept, with their poses.

A recording holds the frames at ``recording.camera_hz`` (0.5 Hz by default), each with the
drone's pose and the camera's intrinsics at capture, so ``fleetd map build FILE.mcap``
rebuilds the map from them without a poses file.  For a map from every frame, record at the
camera's own rate.
"""
from __future__ import annotations

import cv2
import numpy as np

from agents.wire.codec import WireError
from agents.wire.frame import unpack_frame
from fleetd.frames import Frame
from fleetd.perception.camera_model import CameraModel
from fleetd.recording.bus_topics import FRAME_ENCODING
from fleetd.recording.reading import read


class RecordingFrameSource:
    def __init__(self, path):
        rec, messages = read(path)
        self._frames: list[bytes] = [m.data for ch, m in messages if ch.message_encoding == FRAME_ENCODING]
        if not self._frames:
            raise ValueError(f"{path}: no drone frames in this recording (its channels: "
                             f"{', '.join(sorted(c.topic for c in rec.channels.values())) or 'none'})")
        self.names: list[str] = []
        self.poses: dict[str, tuple[float, ...]] = {}
        self.camera: CameraModel | None = None
        for data in self._frames:
            h, _ = unpack_frame(data)
            name = f"{h.drone_id}#{h.seq}"
            self.names.append(name)
            self.poses[name] = (h.stamp_s, h.x_m, h.y_m, h.z_m, h.yaw_rad)
            if self.camera is None:
                i = h.intrinsics
                self.camera = CameraModel(i.width_px, i.height_px, i.fx_px, i.fy_px, i.cx_px, i.cy_px)
        self._index = 0
        self.last_name: str | None = None          # the frame `next_frame` returned last

    def next_frame(self, timeout_s: float = 0.0) -> Frame | None:
        while self._index < len(self._frames):
            data = self._frames[self._index]
            self._index += 1
            try:
                h, jpeg = unpack_frame(data)
            except WireError:
                continue
            image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
            if image is None:
                continue
            i = h.intrinsics
            camera = CameraModel(i.width_px, i.height_px, i.fx_px, i.fy_px, i.cx_px, i.cy_px)
            self.last_name = self.names[self._index - 1]
            return Frame(h.stamp_s, image, h.x_m, h.y_m, h.z_m, h.yaw_rad, h.roll_rad, h.pitch_rad, h.seq, camera,
                         h.drone_id)
        return None

    def close(self) -> None:
        pass
