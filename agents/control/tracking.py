"""Trajectory tracking laws for a unicycle (S8): the thesis's Lyapunov law and Kanayama's damped law.

Errors of the robot (x, y, phi) against the reference robot (x*, y*, phi*, v*, omega*), in
the robot's frame (Kanayama et al. 1990; Nelson 1988)::

    e_x =  cos(phi) (x* - x) + sin(phi) (y* - y)
    e_y = -sin(phi) (x* - x) + cos(phi) (y* - y)
    e_phi = phi* - phi                                      (wrapped to (-pi, pi])

**S8, exactly as the thesis prints it** (``s8_lyapunov``), from V = ½K1(e_x² + e_y²) + ½K2 e_phi²::

    v     = v* cos(e_phi) + K1 e_x
    omega = omega* + (K1 / K2) v* e_y sin(e_phi) / e_phi

along which dV/dt = -K1² e_x² <= 0: V never increases, but nothing damps e_phi directly,
so heading and cross-track errors decay only through their coupling with v* (see
``experiments/fig5_tracking.py`` for what that gives on the thesis's own experiment).

**Kanayama et al.** (ICRA 1990, ``kanayama``), the standard damped variant::

    v     = v* cos(e_phi) + k_x e_x
    omega = omega* + v* (k_y e_y + k_theta sin(e_phi))

Both clamp their output to the motion limits (the laws themselves are unbounded).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from agents.control.law import MotionLimits, SlotReference, clamp, register
from agents.geometry import Pose, wrap_angle


def tracking_errors(pose: Pose, ref: Pose) -> tuple[float, float, float]:
    """(e_x, e_y, e_phi): the reference seen from the robot, in its frame (m, m, rad)."""
    dx, dy = ref.x - pose.x, ref.y - pose.y
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(ref.yaw - pose.yaw)


def sinc(x: float) -> float:
    """sin(x) / x, 1 at 0."""
    return 1.0 - x * x / 6.0 if abs(x) < 1e-4 else math.sin(x) / x


def _limit(v: float, omega: float, limits: MotionLimits) -> tuple[float, float]:
    return clamp(v, limits.v_min_mps, limits.v_max_mps), clamp(omega, -limits.omega_max_radps, limits.omega_max_radps)


@register("s8_lyapunov")
@dataclass(frozen=True)
class LyapunovTracking:
    """The thesis's law (S8); ``lyapunov`` is its V."""

    k1: float = 3.0
    k2: float = 3.0

    def __post_init__(self) -> None:
        if self.k1 <= 0 or self.k2 <= 0:
            raise ValueError("K1 and K2 must be > 0")

    def command(self, e: tuple[float, float, float], v_ref: float, omega_ref: float) -> tuple[float, float]:
        e_x, e_y, e_phi = e
        return (v_ref * math.cos(e_phi) + self.k1 * e_x,
                omega_ref + (self.k1 / self.k2) * v_ref * e_y * sinc(e_phi))

    def lyapunov(self, e: tuple[float, float, float]) -> float:
        e_x, e_y, e_phi = e
        return 0.5 * self.k1 * (e_x * e_x + e_y * e_y) + 0.5 * self.k2 * e_phi * e_phi

    def compute(self, pose: Pose, ref: SlotReference, limits: MotionLimits) -> tuple[float, float]:
        return _limit(*self.command(tracking_errors(pose, ref.pose), ref.v_ref_mps, ref.omega_ref_radps), limits)


@register("kanayama")
@dataclass(frozen=True)
class KanayamaTracking:
    """Kanayama et al.'s law; ``lyapunov`` is its V = ½(e_x² + e_y²) + (1 - cos e_phi) / k_y."""

    k_x: float = 3.0
    k_y: float = 3.0
    k_theta: float = 3.0

    def __post_init__(self) -> None:
        if self.k_x <= 0 or self.k_y <= 0 or self.k_theta <= 0:
            raise ValueError("k_x, k_y and k_theta must be > 0")

    def command(self, e: tuple[float, float, float], v_ref: float, omega_ref: float) -> tuple[float, float]:
        e_x, e_y, e_phi = e
        return (v_ref * math.cos(e_phi) + self.k_x * e_x,
                omega_ref + v_ref * (self.k_y * e_y + self.k_theta * math.sin(e_phi)))

    def lyapunov(self, e: tuple[float, float, float]) -> float:
        e_x, e_y, e_phi = e
        return 0.5 * (e_x * e_x + e_y * e_y) + (1.0 - math.cos(e_phi)) / self.k_y

    def compute(self, pose: Pose, ref: SlotReference, limits: MotionLimits) -> tuple[float, float]:
        return _limit(*self.command(tracking_errors(pose, ref.pose), ref.v_ref_mps, ref.omega_ref_radps), limits)


@dataclass(frozen=True)
class TrackingRun:
    """A closed-loop run: times (s), robot and reference poses, errors, the law's V, commands."""

    t: list[float]
    robot: list[Pose]
    reference: list[Pose]
    errors: list[tuple[float, float, float]]
    lyapunov: list[float]
    commands: list[tuple[float, float]]


def simulate_tracking(law: LyapunovTracking | KanayamaTracking, robot: Pose, reference: Pose, v_ref: float,
                      omega_ref: float, t_end_s: float, dt_s: float = 0.001) -> TrackingRun:
    """The kinematic unicycle under ``law`` (unclamped) following a reference robot that drives at
    (v_ref, omega_ref); both integrated exactly over each step (arcs), the command held per step."""
    def step(p: Pose, v: float, w: float) -> Pose:
        if abs(w) < 1e-12:
            return Pose(p.x + v * dt_s * math.cos(p.yaw), p.y + v * dt_s * math.sin(p.yaw), p.yaw)
        yaw = p.yaw + w * dt_s
        return Pose(p.x + v / w * (math.sin(yaw) - math.sin(p.yaw)), p.y - v / w * (math.cos(yaw) - math.cos(p.yaw)),
                    wrap_angle(yaw))

    out = TrackingRun([], [], [], [], [], [])
    n = int(round(t_end_s / dt_s))
    for k in range(n + 1):
        e = tracking_errors(robot, reference)
        v, w = law.command(e, v_ref, omega_ref)
        out.t.append(k * dt_s)
        out.robot.append(robot)
        out.reference.append(reference)
        out.errors.append(e)
        out.lyapunov.append(law.lyapunov(e))
        out.commands.append((v, w))
        robot, reference = step(robot, v, w), step(reference, v_ref, omega_ref)
    return out


def settling_time(run: TrackingRun, pos_tol_m: float = 0.05, yaw_tol_rad: float = 0.05) -> float | None:
    """The first time after which the errors stay within the tolerances to the end of the run."""
    last_bad = None
    for t, (e_x, e_y, e_phi) in zip(run.t, run.errors):
        if math.hypot(e_x, e_y) > pos_tol_m or abs(e_phi) > yaw_tol_rad:
            last_bad = t
    if last_bad is None:
        return 0.0
    return None if last_bad >= run.t[-1] else last_bad
