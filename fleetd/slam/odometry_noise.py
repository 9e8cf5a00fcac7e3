"""Odometry made from a reference trajectory with a seeded noise model (for scoring SLAM).

Each step between consecutive reference poses is taken in the earlier pose's frame, (dx, dy,
dθ), and perturbed: the translation by a relative error (``translation_frac`` of the step's
length, on each axis), the heading by ``heading_deg_per_m`` per metre travelled plus
``rotation_frac`` of the turn, and a constant heading bias per metre (``bias_deg_per_m``: a
wheel a little larger than the other).  Errors are Gaussian, drawn from the given generator, so
a seed gives the same odometry every time.  Heading errors accumulate along the path, which is
what makes odometry alone drift by metres over a long log.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fleetd.slam.se2 import Pose2, between, compose


@dataclass(frozen=True)
class OdometryNoise:
    translation_frac: float = field(default=0.05, metadata={"ge": 0})    # σ per axis, of the step's length
    heading_deg_per_m: float = field(default=1.5, metadata={"ge": 0})    # σ of the heading, per metre
    rotation_frac: float = field(default=0.02, metadata={"ge": 0})       # σ of the heading, of the turn
    bias_deg_per_m: float = field(default=0.3)                           # a constant heading bias, per metre

    def describe(self) -> str:
        return (f"{self.translation_frac:.0%} of each step's translation per axis, "
                f"{self.heading_deg_per_m:g} deg of heading per m plus {self.rotation_frac:.0%} of each turn, "
                f"heading bias {self.bias_deg_per_m:g} deg/m")


def noisy_increments(reference: list[Pose2], noise: OdometryNoise, rng: np.random.Generator) -> list[Pose2]:
    """The odometry steps between consecutive poses of ``reference`` (n - 1 of them), with noise."""
    out: list[Pose2] = []
    for a, b in zip(reference, reference[1:]):
        dx, dy, dth = between(a, b)
        length = math.hypot(dx, dy)
        sx = noise.translation_frac * length
        dx += rng.normal(0.0, sx) if sx > 0 else 0.0
        dy += rng.normal(0.0, sx) if sx > 0 else 0.0
        sth = math.radians(noise.heading_deg_per_m) * length + noise.rotation_frac * abs(dth)
        dth += (rng.normal(0.0, sth) if sth > 0 else 0.0) + math.radians(noise.bias_deg_per_m) * length
        out.append((dx, dy, dth))
    return out


def integrate(start: Pose2, increments: list[Pose2]) -> list[Pose2]:
    """The poses reached from ``start`` by chaining ``increments`` (len(increments) + 1 poses)."""
    poses = [start]
    for inc in increments:
        poses.append(compose(poses[-1], inc))
    return poses
