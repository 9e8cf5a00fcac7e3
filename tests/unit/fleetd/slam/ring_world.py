"""A synthetic lidar world for SLAM tests: a ring corridor around a block, with pillars and
alcoves at irregular places so that every stretch of it looks different, and a drive that
goes round it, turns about, and goes back (ray-cast scans, seeded range noise)."""
from __future__ import annotations

import math

import numpy as np

from fleetd.slam.carmen import beam_angles
from fleetd.slam.se2 import wrap
from sim_backends.models.lidar import cast_rays

ANGLES = beam_angles(180)           # a SICK-like scanner: 180 beams, 1 degree apart, the front half
RANGE_MAX = 30.0


def box(x0, y0, x1, y1):
    return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]


def segments() -> np.ndarray:
    segs = box(0, 0, 24, 16) + box(5, 5, 19, 11)
    segs += box(2.0, 1.0, 2.6, 1.6) + box(9.0, 0.0, 9.8, 0.7) + box(14.5, 3.9, 15.0, 5.0)
    segs += box(22.6, 6.0, 24.0, 7.5) + box(20.5, 13.0, 21.2, 13.7) + box(11.0, 15.2, 13.5, 16.0)
    segs += box(3.5, 11.0, 5.0, 11.8) + box(0.0, 8.0, 0.8, 8.6) + box(6.0, 4.4, 6.6, 5.0)
    segs += [(16.0, 11.0, 17.0, 12.2), (1.2, 14.0, 2.4, 15.2)]
    return np.array(segs, float)


def waypoints() -> list[tuple[float, float]]:
    """Round the ring anticlockwise, and back clockwise after a turn on the spot."""
    lap = [(2.5, 2.5), (21.5, 2.5), (21.5, 13.5), (2.5, 13.5), (2.5, 2.5), (12.0, 2.5)]
    return lap + lap[-2::-1][:5]


def drive(step_m: float = 0.8, turn_rad: float = math.radians(25)) -> list[tuple[float, float, float]]:
    """Poses along `waypoints`, at most ``step_m`` apart and turning at most ``turn_rad`` per pose."""
    pts = waypoints()
    poses = [(pts[0][0], pts[0][1], 0.0)]
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        heading = math.atan2(y1 - y0, x1 - x0)
        x, y, yaw = poses[-1]
        while abs(wrap(heading - yaw)) > 1e-9:
            yaw = wrap(yaw + max(-turn_rad, min(turn_rad, wrap(heading - yaw))))
            poses.append((x, y, yaw))
        n = max(1, math.ceil(math.hypot(x1 - x0, y1 - y0) / step_m))
        for k in range(1, n + 1):
            poses.append((x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n, heading))
    return poses


def scan(pose, rng: np.random.Generator, noise_m: float = 0.01) -> np.ndarray:
    r = cast_rays(pose[:2], ANGLES + pose[2], RANGE_MAX, segments(), np.zeros((0, 3)))
    return np.where(np.isfinite(r), r + rng.normal(0.0, noise_m, r.shape), RANGE_MAX)


def carmen_log(poses, rng: np.random.Generator, start_s: float = 100.0, dt_s: float = 1.0) -> str:
    """The drive as a CARMEN log of FLASER lines (the poses as the reference fields)."""
    lines = ["# synthetic ring world", "PARAM robot_frontlaser_offset 0.0 nohost 0"]
    for k, p in enumerate(poses):
        r = " ".join(f"{v:.3f}" for v in scan(p, rng))
        t = start_s + k * dt_s
        pose = f"{p[0]:.4f} {p[1]:.4f} {p[2]:.6f}"
        lines.append(f"FLASER {len(ANGLES)} {r} {pose} {pose} {t:.3f} synthetic {t:.3f}")
    return "\n".join(lines) + "\n"


def distance_to_walls(points: np.ndarray) -> np.ndarray:
    """Each point's distance (m) to the nearest wall segment."""
    s = segments()
    a, b = s[None, :, :2], s[None, :, 2:]
    p = points[:, None, :]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1).min(axis=1)
