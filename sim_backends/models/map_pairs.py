"""Pairs of maps with a known transform between them, from random worlds (for S5's trials).

A world is ``rectangles`` random boxes (1–5 m a side, any orientation) in ``world_m``; the
drone's (global) map covers the part x < ``global_width_m`` of it, the boxes filled, at
0.1 m.  The leader's (local) map is what a lidar sees from a short drive inside a
``local_m`` square: the hit points of ray-cast scans, at 0.05 m, in the SLAM's own frame,
which differs from the world by a random similarity (rotation, shift, a scale near 1, as a
drone map's altitude error gives).  ``overlap`` is the fraction of the local map's occupied
cells that lie inside the global map's area.  Pure and seeded: the same generator state
gives the same pair.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from fleetd.mapping.map_matching import Similarity2D, occupied_points
from fleetd.mapping.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from sim_backends.models.lidar import cast_rays


@dataclass(frozen=True)
class MapPair:
    glob: OccupancyGrid
    local: OccupancyGrid
    truth: Similarity2D           # local frame -> global (world) frame
    overlap: float
    boxes: tuple[np.ndarray, ...] = ()   # the world's obstacles (4 x 2 corners each, world m)


def random_boxes(rng: np.random.Generator, world_m: tuple[float, float], count: int) -> list[np.ndarray]:
    """``count`` boxes (each 4 x 2 corners, m) that do not overlap, 1 m from the world's edge."""
    boxes: list[np.ndarray] = []
    centres: list[tuple[float, float, float]] = []
    while len(boxes) < count:
        w, h = rng.uniform(1.0, 5.0, 2)
        cx, cy = rng.uniform(1.0 + 3, world_m[0] - 4), rng.uniform(1.0 + 3, world_m[1] - 4)
        r = 0.5 * math.hypot(w, h)
        if any(math.hypot(cx - x, cy - y) < r + rr + 1.5 for x, y, rr in centres):
            continue
        a = rng.uniform(0, math.pi)
        c, s = math.cos(a), math.sin(a)
        local = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2
        boxes.append(local @ np.array([[c, s], [-s, c]]) + [cx, cy])
        centres.append((cx, cy, r))
    return boxes


def _edges(boxes: list[np.ndarray]) -> np.ndarray:
    return np.array([[*b[k], *b[(k + 1) % 4]] for b in boxes for k in range(4)], float)


def map_pair(rng: np.random.Generator, local_centre_x: float | None = None, world_m=(80.0, 50.0),
             global_width_m: float = 50.0, local_m: float = 22.0, rectangles: int = 30,
             max_rotation_deg: float = 8.0, max_shift_m: float = 2.0, max_scale: float = 0.04) -> MapPair:
    boxes = random_boxes(rng, world_m, rectangles)
    # the global map: filled boxes where the drone flew (x < global_width_m)
    res = 0.1
    shape = (int(world_m[1] / res), int(global_width_m / res))
    cells = np.full(shape, FREE, np.int8)
    for b in boxes:
        cv2.fillPoly(cells, [np.round(b / res - 0.5).astype(np.int32)], OCCUPIED)
    glob = OccupancyGrid(res, 0.0, 0.0, cells)
    # the local map: lidar hits from a drive across the local square
    cx = rng.uniform(local_m / 2, world_m[0] - local_m / 2) if local_centre_x is None else local_centre_x
    cy = rng.uniform(local_m / 2, world_m[1] - local_m / 2)
    segs = _edges(boxes)
    inside = lambda x, y: any(_inside(b, x, y) for b in boxes)     # noqa: E731
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    hits = []
    for t in np.linspace(-0.4, 0.4, 9):
        x, y = cx + t * local_m, cy + 0.3 * local_m * math.sin(3 * t)
        if inside(x, y):
            continue
        r = cast_rays((x, y), angles, 10.0, segs, np.zeros((0, 3)))
        r = r + rng.normal(0.0, 0.02, r.shape)
        ok = np.isfinite(r)
        hits.append(np.column_stack([x + r[ok] * np.cos(angles[ok]), y + r[ok] * np.sin(angles[ok])]))
    world_pts = np.concatenate(hits) if hits else np.zeros((0, 2))
    truth = Similarity2D(math.radians(rng.uniform(-max_rotation_deg, max_rotation_deg)),
                         float(rng.uniform(-max_shift_m, max_shift_m)), float(rng.uniform(-max_shift_m, max_shift_m)),
                         float(1.0 + rng.uniform(-max_scale, max_scale)))
    local_pts = truth.inverse().apply(world_pts) if len(world_pts) else world_pts
    lres = 0.05
    lo = local_pts.min(axis=0) - 1.0 if len(local_pts) else np.zeros(2)
    hi = local_pts.max(axis=0) + 1.0 if len(local_pts) else np.ones(2)
    lshape = tuple(np.ceil((hi - lo)[::-1] / lres).astype(int))
    lcells = np.full(lshape, UNKNOWN, np.int8)
    if len(local_pts):
        ij = np.floor((local_pts - lo) / lres).astype(int)
        lcells[ij[:, 1], ij[:, 0]] = OCCUPIED
    local = OccupancyGrid(lres, float(lo[0]), float(lo[1]), lcells)
    overlap = float((world_pts[:, 0] < global_width_m).mean()) if len(world_pts) else 0.0
    return MapPair(glob, local, truth, overlap, tuple(boxes))


def _inside(box: np.ndarray, x: float, y: float) -> bool:
    def cross(a, b):
        return a[0] * b[1] - a[1] * b[0]
    sign = [cross(box[(k + 1) % 4] - box[k], np.array([x, y]) - box[k]) for k in range(4)]
    return all(s > 0 for s in sign) or all(s < 0 for s in sign)


def transform_error(estimate: Similarity2D, truth: Similarity2D, local: OccupancyGrid) -> tuple[float, float]:
    """(RMS position error over the local map's occupied cells in m, rotation error in deg)."""
    pts = occupied_points(local)
    d = estimate.apply(pts) - truth.apply(pts)
    rot = math.degrees(abs((estimate.theta_rad - truth.theta_rad + math.pi) % (2 * math.pi) - math.pi))
    return float(np.sqrt((d * d).sum(axis=1).mean())), rot
