"""Frames from a directory of images, in file-name order, with an optional CSV of poses.

The CSV (``poses.csv`` in the folder by default) has a header line and the columns
``file,stamp_s,x_m,y_m,alt_m,yaw_rad`` (world ENU, metres and radians); images it does
not list get no pose and a stamp of ``index / rate_hz``.
"""
from __future__ import annotations

import csv
from pathlib import Path

import cv2

from fleetd.frames import Frame

IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff"}
CSV_COLUMNS = ["file", "stamp_s", "x_m", "y_m", "alt_m", "yaw_rad"]


class DirectoryFrameSource:
    def __init__(self, path: str | Path, poses_csv: str | Path | None = None, rate_hz: float = 1.0):
        self.path = Path(path)
        if not self.path.is_dir():
            raise ValueError(f"{self.path}: not a directory of images")
        self.files = sorted(p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.files:
            raise ValueError(f"{self.path}: no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
        self.rate_hz = rate_hz
        self.poses = self._read_poses(Path(poses_csv) if poses_csv else self.path / "poses.csv")
        self._index = 0

    @staticmethod
    def _read_poses(path: Path) -> dict[str, tuple[float, ...]]:
        if not path.exists():
            return {}
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames != CSV_COLUMNS:
                raise ValueError(f"{path}: columns must be {','.join(CSV_COLUMNS)}, got {','.join(reader.fieldnames or [])}")
            out = {}
            for line, row in enumerate(reader, start=2):
                try:
                    out[row["file"]] = tuple(float(row[c]) for c in CSV_COLUMNS[1:])
                except (TypeError, ValueError):
                    raise ValueError(f"{path}:{line}: every column after 'file' must be a number") from None
            return out

    def next_frame(self, timeout_s: float = 0.0) -> Frame | None:
        while self._index < len(self.files):
            f = self.files[self._index]
            k = self._index
            self._index += 1
            image = cv2.imread(str(f), cv2.IMREAD_COLOR)
            if image is None:
                continue   # unreadable file: skip it
            pose = self.poses.get(f.name)
            if pose is None:
                return Frame(k / self.rate_hz, image, seq=k)
            stamp, x, y, alt, yaw = pose
            return Frame(stamp, image, x, y, alt, yaw, seq=k)
        return None

    def close(self) -> None:
        pass
