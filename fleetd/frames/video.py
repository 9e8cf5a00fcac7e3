"""Frames from a video stream URL or file through OpenCV (what a real camera over RTSP/UDP gives).

Each frame is stamped with the station's wall time at capture; a video carries no pose.
"""
from __future__ import annotations

import time

import cv2

from fleetd.frames import Frame


class VideoFrameSource:
    def __init__(self, url: str):
        self.url = url
        self._cap = cv2.VideoCapture(url)
        if not self._cap.isOpened():
            raise ValueError(f"cannot open video source {url!r}")
        self._seq = 0

    def next_frame(self, timeout_s: float = 0.0) -> Frame | None:
        ok, image = self._cap.read()
        if not ok or image is None:
            return None
        self._seq += 1
        return Frame(time.time(), image, seq=self._seq)

    def close(self) -> None:
        self._cap.release()
