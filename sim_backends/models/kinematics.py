"""Unicycle kinematics with speed and acceleration limits (pure).

    x' = v cos(yaw),  y' = v sin(yaw),  yaw' = omega

The commanded (v, omega) is first clipped to the speed limits, then reached at most at
the acceleration limits (at the braking limits for a halt: ``brake=True``, the motor board's
emergency deceleration); the pose is integrated along the exact arc over ``dt``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from agents.geometry import wrap_angle


@dataclass(frozen=True, slots=True)
class UnicycleState:
    x: float
    y: float
    yaw: float
    v: float = 0.0
    omega: float = 0.0


@dataclass(frozen=True, slots=True)
class UnicycleLimits:
    v_max: float
    omega_max: float
    accel: float
    alpha: float
    brake: float = math.inf          # m/s^2 when halting
    brake_alpha: float = math.inf    # rad/s^2 when halting


def _approach(current: float, target: float, max_step: float) -> float:
    delta = target - current
    if delta > max_step:
        return current + max_step
    if delta < -max_step:
        return current - max_step
    return target


def unicycle_step(s: UnicycleState, v_cmd: float, omega_cmd: float, lim: UnicycleLimits, dt: float,
                  brake: bool = False) -> UnicycleState:
    v_target = max(-lim.v_max, min(lim.v_max, v_cmd))
    w_target = max(-lim.omega_max, min(lim.omega_max, omega_cmd))
    v = _approach(s.v, v_target, (lim.brake if brake else lim.accel) * dt)
    w = _approach(s.omega, w_target, (lim.brake_alpha if brake else lim.alpha) * dt)
    if abs(w) > 1e-9:
        r = v / w
        yaw1 = s.yaw + w * dt
        x = s.x + r * (math.sin(yaw1) - math.sin(s.yaw))
        y = s.y - r * (math.cos(yaw1) - math.cos(s.yaw))
    else:
        yaw1 = s.yaw
        x = s.x + v * dt * math.cos(s.yaw)
        y = s.y + v * dt * math.sin(s.yaw)
    return UnicycleState(x, y, wrap_angle(yaw1), v, w)
