"""Obstacle pixels in the mosaic (S3): a colour and texture model of traversable ground.

A seen pixel is traversable when its HSV colour (OpenCV ranges: H 0–179, S and V 0–255)
falls in one of the model's boxes and, when ``texture_max`` is set, the local standard
deviation of brightness around it stays below that; every other seen pixel is an
obstacle.  The mask is then cleaned by a morphological opening and closing of
``smooth_m`` and regions smaller than ``min_area_m2`` are dropped.

The defaults fit the simulator's ground (dry grass, hue about 45, saturation about 105)
and its obstacles (grey, saturation about 55).  For real ground, see docs/mapping.md:
typically one box for vegetation (H 30–90, S > 60) and one for bare soil or sand
(H 8–30, S 40–160, V 60–230), with ``texture_max`` against rubble and bushes.
"""
from __future__ import annotations


from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass(frozen=True)
class HsvBox:
    """An HSV range of traversable ground (OpenCV ranges: H 0–179, S and V 0–255), [low, high] each."""

    h: tuple[int, int] = (25, 70)
    s: tuple[int, int] = (70, 255)
    v: tuple[int, int] = (30, 255)

    def __post_init__(self) -> None:
        for name, (lo, hi), top in (("h", self.h, 179), ("s", self.s, 255), ("v", self.v, 255)):
            if not 0 <= lo <= hi <= top:
                raise ValueError(f"{name} must be [low, high] with 0 <= low <= high <= {top}")


@dataclass(frozen=True)
class ObstacleModel:
    """What ground is traversable (config: ``mapping.obstacles``): colour boxes, texture limit (grey-level
    standard deviation over ``texture_window_m``), the cleaning radius and the smallest region kept."""

    traversable_hsv: tuple[HsvBox, ...] = field(default=(HsvBox(),), metadata={"min_length": 1})
    texture_max: float | None = field(default=None, metadata={"gt": 0})
    texture_window_m: float = field(default=0.5, metadata={"gt": 0})
    smooth_m: float = field(default=0.15, metadata={"ge": 0})
    min_area_m2: float = field(default=0.5, metadata={"ge": 0})


def obstacle_mask(image: np.ndarray, seen: np.ndarray, res_m: float, model: ObstacleModel) -> np.ndarray:
    """Boolean obstacle mask of a BGR mosaic image at ``res_m`` metres per pixel; unseen pixels are never obstacles."""
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    free = np.zeros(image.shape[:2], np.uint8)
    for box in model.traversable_hsv:
        lo = np.array([box.h[0], box.s[0], box.v[0]], np.uint8)
        hi = np.array([box.h[1], box.s[1], box.v[1]], np.uint8)
        free |= cv2.inRange(hsv, lo, hi)
    if model.texture_max is not None:
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float32)
        k = max(3, int(round(model.texture_window_m / res_m)) | 1)
        mean = cv2.blur(gray, (k, k))
        std = np.sqrt(np.maximum(cv2.blur(gray * gray, (k, k)) - mean * mean, 0.0))
        free[std > model.texture_max] = 0
    obstacle = ((free == 0) & seen).astype(np.uint8)
    r = int(round(model.smooth_m / res_m))
    if r > 0:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        obstacle = cv2.morphologyEx(obstacle, cv2.MORPH_OPEN, kernel)
        obstacle = cv2.morphologyEx(obstacle, cv2.MORPH_CLOSE, kernel)
    min_px = model.min_area_m2 / (res_m * res_m)
    if min_px > 0:
        n, labels, stats, _ = cv2.connectedComponentsWithStats(obstacle, connectivity=8)
        small = np.nonzero(stats[:, cv2.CC_STAT_AREA] < min_px)[0]
        small = small[small > 0]
        if len(small):
            obstacle[np.isin(labels, small)] = 0
    return (obstacle > 0) & seen


def contours_px(mask: np.ndarray) -> list[np.ndarray]:
    """Outer contours of the mask's regions, (N, 2) float arrays in pixel coordinates (pixel centres).

    A contour traced through boundary pixel centres lies half a pixel inside the region's edge;
    tracing on a mask upsampled 4x brings it to an eighth of a pixel."""
    up = 4
    big = cv2.resize(mask.astype(np.uint8), None, fx=up, fy=up, interpolation=cv2.INTER_NEAREST)
    found, _ = cv2.findContours(big, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return [(c.reshape(-1, 2).astype(np.float64) + 0.5) / up - 0.5 for c in found if len(c) >= 3]


def polygon_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


