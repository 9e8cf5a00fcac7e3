"""The CARMEN log format's laser lines (``FLASER``), parsed from text (no files here).

``FLASER n r_1 … r_n x y θ odom_x odom_y odom_θ ipc_timestamp ipc_hostname logger_timestamp``:
n ranges (m), beam i at −90° + i·180°/n counter-clockwise from the heading (i = 0 points to
the robot's right; n = 180 gives 1° steps, see `beam_angles`); the pose fields are the laser's pose (m, rad) in
the log's world frame.  In the "corrected" logs of the Radish data sets that pose is the
published offline correction, so it serves as the reference trajectory, never as an input.
Other message types (ODOM, PARAM, comments) are skipped.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LaserScan:
    """One FLASER line: its ranges, the beams' angles from the heading, and its logged pose."""

    ranges_m: np.ndarray
    angles_rad: np.ndarray
    pose: tuple[float, float, float]      # the logged pose of the laser (the reference, in corrected logs)
    odometry: tuple[float, float, float]  # the logged odometry pose at the scan (raw logs: the robot's odometry)
    timestamp_s: float                    # the line's last field (the logger's clock)


def beam_angles(n: int) -> np.ndarray:
    """The angles (rad, counter-clockwise from the heading) of a FLASER line's n beams over 180°:
    an even n splits it into n steps from −90° (180 beams: 1°), an odd n runs −90°..+90° inclusive."""
    step = math.pi / (n - 1) if n % 2 == 1 and n > 1 else math.pi / n
    return -math.pi / 2 + step * np.arange(n)


def parse_flaser(lines: Iterable[str], source: str = "<log>") -> list[LaserScan]:
    """Every FLASER line of ``lines``; `ValueError` naming ``source`` and the line for a malformed one."""
    scans: list[LaserScan] = []
    angles: dict[int, np.ndarray] = {}
    for number, line in enumerate(lines, 1):
        if not line.startswith("FLASER "):
            continue
        fields = line.split()
        try:
            n = int(fields[1])
            if n < 1 or len(fields) != n + 11:
                raise ValueError(f"{len(fields)} fields for {n} ranges (expected {n + 11})")
            ranges = np.array(fields[2:2 + n], float)
            x, y, yaw, ox, oy, oyaw = (float(v) for v in fields[2 + n:8 + n])
            stamp = float(fields[-1])
        except (ValueError, IndexError) as exc:
            raise ValueError(f"{source}:{number}: malformed FLASER line: {exc}") from None
        if n not in angles:
            angles[n] = beam_angles(n)
        scans.append(LaserScan(ranges, angles[n], (x, y, yaw), (ox, oy, oyaw), stamp))
    return scans
