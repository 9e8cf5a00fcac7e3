"""`FrameSource`: where the drone's camera frames come from (adapter layer).

Implementations, chosen by name (`make_frame_source`):

* ``bus`` (`fleetd.frames.bus`): frames published on the bus as JPEG with their capture
  time and the drone pose at capture (the simulated camera, or a companion computer);
* ``directory`` (`fleetd.frames.directory`): a folder of images, with an optional CSV of
  poses;
* ``video`` (`fleetd.frames.video`): a video stream URL or file through OpenCV (RTSP/UDP
  from a real camera); frames carry their capture time and no pose.

Belongs here: reading frames from a transport, a folder or a stream.  Not here: the
`Frame` value itself (`fleetd.mapping.frame`) or what is done with it (the map builder).
"""
from __future__ import annotations

from typing import Callable, Protocol

from fleetd.mapping.frame import Frame

LAYER = "adapter"

__all__ = ["Frame", "FrameSource", "make_frame_source"]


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
