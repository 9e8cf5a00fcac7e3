"""Scan-to-map matching (S4's front end): where a scan fits the map best, near a guess.

The map's occupied cells become a likelihood field: each cell scores exp(-d² / 2σ²) for its
distance d to the nearest occupied cell (``sigma_m``), so a return near a wall scores about 1
and one in open space about 0.  A scan's score at a pose is the mean of the field at its
returns put in the world through that pose.

`match` searches the window ``window_m`` x ``window_m`` x ``window_rad`` around the guess in
two passes, in the style of correlative scan matchers: a coarse grid (``coarse_m``,
``coarse_rad``), then a fine grid of one coarse step around the best coarse pose (the map's
resolution and ``fine_rad``).  It returns the best pose, its score, and how sharp the peak is
(the score's spread over the fine grid as a covariance, for the pose's uncertainty).  Poses
are (x, y, yaw) in the map's world frame, metres and radians.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass(frozen=True)
class MatchParams:
    window_m: float = field(default=1.0, metadata={"gt": 0})          # search +- this in x and y
    window_rad: float = field(default=math.radians(30), metadata={"gt": 0})
    coarse_m: float = field(default=0.1, metadata={"gt": 0})
    coarse_rad: float = field(default=math.radians(2), metadata={"gt": 0})
    fine_rad: float = field(default=math.radians(0.25), metadata={"gt": 0})
    sigma_m: float = field(default=0.1, metadata={"gt": 0})           # the likelihood field's width
    max_points: int = field(default=180, metadata={"ge": 10})         # returns used (evenly thinned)
    distinct_m: float = field(default=0.5, metadata={"gt": 0})        # a runner-up pose is this far away,
    distinct_rad: float = field(default=math.radians(10), metadata={"gt": 0})   # or turned this much


@dataclass(frozen=True)
class Match:
    x: float
    y: float
    yaw: float
    score: float                  # mean likelihood of the returns, 0..1
    covariance: np.ndarray        # 3 x 3 over (x, y, yaw) from the fine grid's scores
    runner_up: float = 0.0        # the best coarse score of a distinct pose (> distinct_m or distinct_rad away)


def likelihood_field(occupied: np.ndarray, res_m: float, sigma_m: float) -> np.ndarray:
    """exp(-d² / 2σ²) of each cell's distance d (m) to the nearest occupied cell (float32)."""
    free = np.where(occupied, 0, 255).astype(np.uint8)
    d = cv2.distanceTransform(free, cv2.DIST_L2, 5) * res_m
    return np.exp(-(d * d) / (2.0 * sigma_m * sigma_m)).astype(np.float32)


def scan_points(angles_rad: np.ndarray, ranges_m: np.ndarray, range_max_m: float, max_points: int) -> np.ndarray:
    """The returns (n x 2, the lidar's frame, m), at most ``max_points``, evenly thinned."""
    r = np.asarray(ranges_m, float)
    a = np.asarray(angles_rad, float)
    ok = np.isfinite(r) & (r < range_max_m)
    pts = np.column_stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])])
    if len(pts) > max_points:
        pts = pts[np.linspace(0, len(pts) - 1, max_points).round().astype(int)]
    return pts


class ScanMatcher:
    """Scores scans against one map: the likelihood field is built once per map."""

    def __init__(self, occupied: np.ndarray, res_m: float, x0_m: float, y0_m: float,
                 params: MatchParams = MatchParams()):
        self.res_m, self.x0_m, self.y0_m, self.params = res_m, x0_m, y0_m, params
        self.field = likelihood_field(occupied, res_m, params.sigma_m)

    def scores(self, points: np.ndarray, xs: np.ndarray, ys: np.ndarray, yaws: np.ndarray) -> np.ndarray:
        """Scores of ``points`` (lidar frame) at every pose of the grid xs x ys x yaws (shape nx, ny, nyaw)."""
        h, w = self.field.shape
        out = np.zeros((len(xs), len(ys), len(yaws)), np.float64)
        for k, yaw in enumerate(yaws):
            c, s = math.cos(yaw), math.sin(yaw)
            rx = points[:, 0] * c - points[:, 1] * s
            ry = points[:, 0] * s + points[:, 1] * c
            col = np.floor((xs[:, None] + rx[None, :] - self.x0_m) / self.res_m).astype(np.int64)   # nx x n
            row = np.floor((ys[:, None] + ry[None, :] - self.y0_m) / self.res_m).astype(np.int64)   # ny x n
            cin, rin = (col >= 0) & (col < w), (row >= 0) & (row < h)
            col, row = np.clip(col, 0, w - 1), np.clip(row, 0, h - 1)
            vals = self.field[row[None, :, :], col[:, None, :]]                                      # nx x ny x n
            vals = vals * (cin[:, None, :] & rin[None, :, :])
            out[:, :, k] = vals.mean(axis=2)
        return out

    def match(self, angles_rad: np.ndarray, ranges_m: np.ndarray, range_max_m: float,
              guess: tuple[float, float, float]) -> Match | None:
        """The best pose of the scan near ``guess``; None for a scan with too few returns (< 10)."""
        return self.match_points(scan_points(angles_rad, ranges_m, range_max_m, self.params.max_points), guess)

    def match_points(self, points: np.ndarray, guess: tuple[float, float, float],
                     prior_covariance: np.ndarray | None = None,
                     window: tuple[float, float] | None = None) -> Match | None:
        """The best pose near ``guess`` of returns ``points`` (n x 2, the lidar's frame); None below 10.

        With ``prior_covariance`` (3 x 3, of the guess: the odometry's), each pose's score is
        weighted by the prior's density there, exp(-d'Σ⁻¹d / 2), so a far pose must fit much
        better than one near the guess to win; the returned score is the unweighted fit.
        ``window`` (m, rad) replaces the parameters' search window for this call."""
        p = self.params
        window_m, window_rad = window or (p.window_m, p.window_rad)
        pts = points
        if len(pts) < 10:
            return None
        if len(pts) > p.max_points:
            pts = pts[np.linspace(0, len(pts) - 1, p.max_points).round().astype(int)]
        gx, gy, gyaw = guess

        def axis(centre: float, half: float, step: float) -> np.ndarray:
            n = max(1, int(math.ceil(half / step)))
            return centre + step * np.arange(-n, n + 1)

        xs, ys, yaws = axis(gx, window_m, p.coarse_m), axis(gy, window_m, p.coarse_m), \
            axis(gyaw, window_rad, p.coarse_rad)
        prior = None if prior_covariance is None else np.linalg.inv(prior_covariance)
        coarse = self.scores(pts, xs, ys, yaws)
        i, j, k = np.unravel_index(np.argmax(_weighted(coarse, xs, ys, yaws, guess, prior)), coarse.shape)
        far = ((np.hypot(xs[:, None] - xs[i], ys[None, :] - ys[j]) > p.distinct_m)[:, :, None]
               | (np.abs(yaws - yaws[k]) > p.distinct_rad)[None, None, :])
        runner_up = float(coarse[far].max()) if far.any() else 0.0
        fine_m = min(self.res_m, p.coarse_m) / 2.0
        fx, fy, fyaw = axis(xs[i], p.coarse_m, fine_m), axis(ys[j], p.coarse_m, fine_m), \
            axis(yaws[k], p.coarse_rad, p.fine_rad)
        fine = self.scores(pts, fx, fy, fyaw)
        i, j, k = np.unravel_index(np.argmax(_weighted(fine, fx, fy, fyaw, guess, prior)), fine.shape)
        return Match(float(fx[i]), float(fy[j]), float(fyaw[k]), float(fine[i, j, k]),
                     _peak_covariance(fine, fx, fy, fyaw), runner_up)


def _weighted(scores: np.ndarray, xs, ys, yaws, guess, information: np.ndarray | None) -> np.ndarray:
    """``scores`` times the prior's density exp(-d'Ωd / 2) around ``guess`` (unchanged without Ω)."""
    if information is None:
        return scores
    X, Y, T = np.meshgrid(xs - guess[0], ys - guess[1], (yaws - guess[2] + math.pi) % (2 * math.pi) - math.pi,
                          indexing="ij")
    d = np.stack([X, Y, T], axis=-1)
    return scores * np.exp(-0.5 * np.einsum("...i,ij,...j->...", d, information, d))


def _peak_covariance(scores: np.ndarray, xs: np.ndarray, ys: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """The covariance of the poses weighted by their score above the grid's median (how sharp the peak is)."""
    w = np.clip(scores - np.median(scores), 0.0, None)
    if w.sum() <= 0:
        return np.diag([np.ptp(xs) ** 2, np.ptp(ys) ** 2, np.ptp(yaws) ** 2])
    X, Y, T = np.meshgrid(xs, ys, yaws, indexing="ij")
    pose = np.stack([X.ravel(), Y.ravel(), T.ravel()], axis=1)
    w = w.ravel() / w.sum()
    mean = w @ pose
    d = pose - mean
    return (d * w[:, None]).T @ d
