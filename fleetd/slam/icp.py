"""Point-to-line ICP: the local refinement after the correlative search (S4's front end).

The correlative matcher (`scan_match`) finds the right basin on a grid of a few centimetres
and a quarter degree; this refines it to the precision of the returns themselves, which is
what relative errors of a few centimetres over ten scans need (a 0.3° heading error alone
moves a point 7 m ahead by 4 cm).  Each return, put in the world through the current pose, is
paired with the nearest point of the reference cloud (a k-d tree) and its residual is the
distance along that point's surface normal (from its neighbours by PCA); Gauss–Newton with
Huber weights on the pairs closer than ``max_pair_m``, for a few iterations.

The covariance is σ²(JᵀWJ)⁻¹ from the last step, σ² the weighted residual variance: large
along a corridor, where the walls leave the pose free, small in a cluttered room.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from fleetd.slam.se2 import Pose2, transform_points, wrap


@dataclass(frozen=True)
class IcpParams:
    max_pair_m: float = field(default=0.3, metadata={"gt": 0})       # pairs farther apart are ignored
    huber_m: float = field(default=0.05, metadata={"gt": 0})
    iterations: int = field(default=10, metadata={"ge": 1})
    normal_neighbours: int = field(default=6, metadata={"ge": 3})
    max_normal_spread: float = field(default=0.3, metadata={"gt": 0})  # λ_min/λ_max above: not a line, unused
    min_pairs: int = field(default=30, metadata={"ge": 3})


@dataclass(frozen=True)
class IcpResult:
    pose: Pose2
    covariance: np.ndarray      # 3 x 3 over (x, y, yaw)
    pairs: int                  # pairs used in the last iteration
    rms_m: float                # their RMS point-to-line distance


class Reference:
    """A cloud of reference points (world frame, n x 2) with normals, searched by a k-d tree."""

    def __init__(self, points: np.ndarray, params: IcpParams = IcpParams()):
        self.params = params
        pts = np.asarray(points, float)
        tree = cKDTree(pts)
        k = min(params.normal_neighbours, len(pts))
        _, nb = tree.query(pts, k=k)
        nbp = pts[nb]                                              # n x k x 2
        centred = nbp - nbp.mean(axis=1, keepdims=True)
        cov = np.einsum("nki,nkj->nij", centred, centred) / k
        w, v = np.linalg.eigh(cov)                                 # ascending eigenvalues
        good = w[:, 0] <= params.max_normal_spread * np.maximum(w[:, 1], 1e-12)
        self.points, self.normals = pts[good], v[good, :, 0]
        self.tree = cKDTree(self.points) if len(self.points) else None

    def align(self, scan_points: np.ndarray, guess: Pose2) -> IcpResult | None:
        """The pose of ``scan_points`` (lidar frame) refined from ``guess``; None without enough pairs."""
        p = self.params
        if self.tree is None or len(scan_points) < p.min_pairs:
            return None
        x = np.array(guess, float)
        result = None
        for _ in range(p.iterations):
            world = transform_points(tuple(x), scan_points)
            d, idx = self.tree.query(world, distance_upper_bound=p.max_pair_m)
            ok = np.isfinite(d)
            if ok.sum() < p.min_pairs:
                return None
            src, q, n = scan_points[ok], self.points[idx[ok]], self.normals[idx[ok]]
            w_pts = world[ok]
            r = np.einsum("ni,ni->n", w_pts - q, n)                  # signed point-to-line distances
            c, s = math.cos(x[2]), math.sin(x[2])
            dpdth = np.column_stack([-s * src[:, 0] - c * src[:, 1], c * src[:, 0] - s * src[:, 1]])
            J = np.column_stack([n[:, 0], n[:, 1], np.einsum("ni,ni->n", dpdth, n)])
            a = np.abs(r)
            w = np.where(a <= p.huber_m, 1.0, p.huber_m / np.maximum(a, 1e-12))
            H = J.T @ (J * w[:, None])
            g = J.T @ (w * r)
            try:
                dx = -np.linalg.solve(H + 1e-9 * np.eye(3), g)
            except np.linalg.LinAlgError:
                return None
            x = x + dx
            x[2] = wrap(x[2])
            sigma2 = float((w * r * r).sum() / max(w.sum() - 3, 1.0))
            result = (H, sigma2, int(ok.sum()), float(math.sqrt(np.mean(r * r))))
            if abs(dx[0]) < 1e-4 and abs(dx[1]) < 1e-4 and abs(dx[2]) < 1e-5:
                break
        H, sigma2, pairs, rms = result
        # A small ridge keeps a direction the returns leave free (a corridor's length) at a huge
        # variance instead of dropping it, as a pseudo-inverse would.
        cov = sigma2 * np.linalg.inv(H + 1e-6 * np.eye(3))
        return IcpResult((float(x[0]), float(x[1]), float(x[2])), cov, pairs, rms)
