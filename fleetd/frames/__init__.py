"""`FrameSource`: where the drone's camera frames come from.

Implementations, chosen by name (`make_frame_source`):

* ``bus`` (`fleetd.frames.bus`): frames published on the bus as JPEG with their capture
  time and the drone pose at capture (the simulated camera, or a companion computer);
* ``directory`` (`fleetd.frames.directory`): a folder of images, with an optional CSV of
  poses;
* ``video`` (`fleetd.frames.video`): a video stream URL or file through OpenCV (RTSP/UDP
  from a real camera); frames carry their capture time and no pose.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from fleetd.drone.camera_model import CameraModel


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


class FrameSource(Protocol):
    def next_frame(self, timeout_s: float) -> Frame | None:
        """The next frame, or None if none came within ``timeout_s`` (or the source is exhausted)."""
        ...

    def close(self) -> None: ...


def make_frame_source(name: str, **kwargs) -> FrameSource:
    from fleetd.frames import bus, directory, video

    factories: dict[str, Callable[..., FrameSource]] = {
        "bus": bus.BusFrameSource, "directory": directory.DirectoryFrameSource, "video": video.VideoFrameSource}
    try:
        factory = factories[name]
    except KeyError:
        raise ValueError(f"unknown frame source {name!r}; known: {', '.join(sorted(factories))}") from None
    return factory(**kwargs)
