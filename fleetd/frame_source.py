"""`FrameSource`: where drone camera frames come from (the bus, a directory, a video URL).  Seam only for now."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Frame:
    """An image (H x W x 3, uint8, BGR) with its capture time and the drone pose at capture."""

    stamp_s: float
    image: np.ndarray
    x_m: float
    y_m: float
    alt_m: float
    yaw_rad: float


class FrameSource(Protocol):
    def next_frame(self, timeout_s: float) -> Frame | None: ...

    def close(self) -> None: ...
