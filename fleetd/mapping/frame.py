"""`Frame`: one drone camera image with its capture time and the camera pose at capture (a value).

Frame sources (`fleetd.frames`) make them; the map builder (`fleetd.station.map_builder`)
places them in the mosaic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fleetd.perception.camera_model import CameraModel


@dataclass(frozen=True)
class Frame:
    """An image (H x W x 3, uint8, BGR) with its capture time and the camera pose at capture.

    Pose fields are world ENU metres / radians; NaN where the source does not know them.
    ``camera`` is the intrinsics when the source knows them (the bus frames carry them).
    """

    stamp_s: float
    image: np.ndarray
    x_m: float = math.nan
    y_m: float = math.nan
    alt_m: float = math.nan
    yaw_rad: float = math.nan
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    seq: int = 0
    camera: CameraModel | None = None
    source: str = ""          # who took it (the drone's id), when known

    @property
    def has_pose(self) -> bool:
        return all(math.isfinite(v) for v in (self.x_m, self.y_m, self.alt_m, self.yaw_rad))
