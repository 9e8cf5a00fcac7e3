"""A differential base's kinematics: body velocity <-> wheel speeds, and wheel-encoder odometry.

Pure.  Frames: the body's forward speed ``v`` (m/s) and yaw rate ``omega`` (rad/s,
counter-clockwise positive); the odometry pose is in the robot's own drifting ``odom``
frame (m, rad), starting at zero where the first encoder reading was taken.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

INT32 = 1 << 32


@dataclass(frozen=True)
class WheelGeometry:
    counts_per_rev: float
    wheel_diameter_m: float
    track_m: float          # between the wheels' contact lines

    @property
    def counts_per_m(self) -> float:
        return self.counts_per_rev / (math.pi * self.wheel_diameter_m)

    def wheel_speeds(self, v_mps: float, omega_radps: float) -> tuple[float, float]:
        """(left, right) wheel speeds, m/s."""
        half = 0.5 * self.track_m * omega_radps
        return v_mps - half, v_mps + half

    def body_velocity(self, left_mps: float, right_mps: float) -> tuple[float, float]:
        """(v, omega) of the body for these wheel speeds."""
        return 0.5 * (left_mps + right_mps), (right_mps - left_mps) / self.track_m


def counter_delta(new: int, old: int) -> int:
    """The signed change of a 32-bit encoder counter that may have wrapped."""
    d = (new - old) % INT32
    return d - INT32 if d >= INT32 // 2 else d


@dataclass
class EncoderOdometry:
    """Integrates the two wheels' encoder counters into a pose (midpoint rule)."""

    geometry: WheelGeometry
    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0
    v_mps: float = 0.0
    omega_radps: float = 0.0
    _last: tuple[int, int, float] | None = None

    def update(self, left_counts: int, right_counts: int, stamp_s: float) -> bool:
        """Take a reading of both counters at ``stamp_s``; False for the first (it only sets the start)."""
        if self._last is None:
            self._last = (left_counts, right_counts, stamp_s)
            return False
        l0, r0, t0 = self._last
        self._last = (left_counts, right_counts, stamp_s)
        per_m = self.geometry.counts_per_m
        dl, dr = counter_delta(left_counts, l0) / per_m, counter_delta(right_counts, r0) / per_m
        ds, dyaw = self.geometry.body_velocity(dl, dr)
        heading = self.yaw_rad + 0.5 * dyaw
        self.x_m += ds * math.cos(heading)
        self.y_m += ds * math.sin(heading)
        self.yaw_rad = math.remainder(self.yaw_rad + dyaw, 2 * math.pi)
        dt = stamp_s - t0
        if dt > 0:
            self.v_mps, self.omega_radps = ds / dt, dyaw / dt
        return True

    def restart(self) -> None:
        """The counters were reset or the controller power-cycled: the next reading starts afresh
        (the pose carries on from where it was)."""
        self._last = None
