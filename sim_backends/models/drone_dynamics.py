"""Bounded multirotor dynamics in the local ENU frame (pure).

A point mass with yaw: the velocity is driven towards a commanded velocity at most at
the acceleration limit, horizontal speed is capped, climb and descent rates are capped
separately, yaw turns at most at the yaw-rate limit.  The ground (z = 0) stops descent.
Attitude is not simulated beyond what the acceleration implies (small-angle tilt).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from agents.geometry import wrap_angle

G = 9.80665


@dataclass(frozen=True, slots=True)
class DroneState:
    x: float          # east, m
    y: float          # north, m
    z: float          # up, above the ground, m
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    yaw: float = 0.0  # ENU yaw, rad
    roll: float = 0.0
    pitch: float = 0.0

    @property
    def on_ground(self) -> bool:
        return self.z <= 1e-3 and self.vz <= 1e-3


@dataclass(frozen=True, slots=True)
class DroneLimits:
    speed: float
    accel: float
    climb: float
    descent: float
    yaw_rate: float


def velocity_towards(s: DroneState, tx: float, ty: float, tz: float, lim: DroneLimits, speed: float | None = None,
                     gain: float = 0.8) -> tuple[float, float, float]:
    """A velocity command that flies to (tx, ty, tz), slowing down in the last metres."""
    dx, dy, dz = tx - s.x, ty - s.y, tz - s.z
    d = math.hypot(dx, dy)
    v_h = min(speed or lim.speed, lim.speed, gain * d, math.sqrt(2 * lim.accel * 0.8 * d))
    vx, vy = (dx / d * v_h, dy / d * v_h) if d > 1e-9 else (0.0, 0.0)
    vz = max(-lim.descent, min(lim.climb, gain * dz))
    return vx, vy, vz


def step(s: DroneState, v_cmd: tuple[float, float, float], yaw_cmd: float | None, lim: DroneLimits,
         dt: float) -> DroneState:
    vx_c, vy_c, vz_c = v_cmd
    h = math.hypot(vx_c, vy_c)
    if h > lim.speed:
        vx_c, vy_c = vx_c * lim.speed / h, vy_c * lim.speed / h
    vz_c = max(-lim.descent, min(lim.climb, vz_c))
    ax, ay, az = vx_c - s.vx, vy_c - s.vy, vz_c - s.vz
    a = math.sqrt(ax * ax + ay * ay + az * az)
    max_dv = lim.accel * dt
    if a > max_dv:
        ax, ay, az = ax * max_dv / a, ay * max_dv / a, az * max_dv / a
    vx, vy, vz = s.vx + ax, s.vy + ay, s.vz + az
    x, y, z = s.x + vx * dt, s.y + vy * dt, s.z + vz * dt
    if z <= 0.0:
        z, vz = 0.0, max(vz, 0.0)
        if vz == 0.0:
            vx = vy = 0.0   # on the ground: no sliding
    yaw = s.yaw
    if yaw_cmd is not None:
        dyaw = wrap_angle(yaw_cmd - s.yaw)
        yaw = wrap_angle(s.yaw + max(-lim.yaw_rate * dt, min(lim.yaw_rate * dt, dyaw)))
    # Small-angle tilt from the horizontal acceleration, in the body frame.
    axb = (ax / dt) * math.cos(yaw) + (ay / dt) * math.sin(yaw) if dt > 0 else 0.0
    ayb = -(ax / dt) * math.sin(yaw) + (ay / dt) * math.cos(yaw) if dt > 0 else 0.0
    return DroneState(x, y, z, vx, vy, vz, yaw, roll=math.atan2(ayb, G), pitch=math.atan2(axb, G))
