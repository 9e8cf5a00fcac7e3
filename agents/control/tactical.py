"""The thesis's tactical laws (S14), as `Controller`s.

``tactical_reform`` — going to a new slot while the group re-forms:

    v = k_v * l,        omega = k_omega * (alpha - theta)

l the distance to the slot, alpha its bearing, theta the robot's heading (world frame).
Within ``arrive_m`` (d*) of a still slot the robot stops and turns to the slot's heading.

``tactical_keep`` — keeping formation on the move:

    u = k_v * V + k_c * sum_{|r_ij| < d} (-r_ij / |r_ij|) (d - |r_ij|) + k_eps * eps_P
    v = u . (cos theta, sin theta),     omega = k_omega * eps_phi

V the group's velocity (``SlotReference.group_velocity``, world m/s), r_ij the neighbours
closer than ``separation_m`` (d), eps_P the position error to the slot, eps_phi the angle
from the heading to u (to the slot's heading when u is nearly 0).  A unicycle cannot move
sideways, so the vector u is driven as a forward speed and a turn toward it.

One sign is not as printed: the summary defines r_ij as the position of robot i relative to
robot j (r_i - r_j), which makes -r_ij point from i toward j and the term pull close robots
together.  The term is called separation, so here r_ij is taken from i to j (r_j - r_i)
and the term pushes them apart.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from agents.control.law import MotionLimits, SlotReference, clamp, register
from agents.geometry import Pose, wrap_angle


@register("tactical_reform")
@dataclass(frozen=True)
class TacticalReform:
    k_v: float = 0.5
    k_omega: float = 1.5
    arrive_m: float = 0.05
    # 0: as printed; 1: v is scaled by max(0, cos(alpha - theta)), so a robot facing away from
    # its slot turns before it drives (as printed, v = k_v*l at any heading swings it wide).
    face_first: float = 0.0

    def __post_init__(self) -> None:
        if self.face_first not in (0.0, 1.0):
            raise ValueError(f"face_first must be 0 or 1, not {self.face_first}")

    def compute(self, pose: Pose, ref: SlotReference, limits: MotionLimits) -> tuple[float, float]:
        dx, dy = ref.pose.x - pose.x, ref.pose.y - pose.y
        dist = math.hypot(dx, dy)
        if dist <= self.arrive_m:
            omega = self.k_omega * wrap_angle(ref.pose.yaw - pose.yaw)
            return 0.0, clamp(omega, -limits.omega_max_radps, limits.omega_max_radps)
        alpha = math.atan2(dy, dx)
        heading_error = wrap_angle(alpha - pose.yaw)
        v = self.k_v * dist
        if self.face_first:
            v *= max(0.0, math.cos(heading_error))
        omega = self.k_omega * heading_error
        return (clamp(v, limits.v_min_mps, limits.v_max_mps),
                clamp(omega, -limits.omega_max_radps, limits.omega_max_radps))


@register("tactical_keep")
@dataclass(frozen=True)
class TacticalKeep:
    uses_neighbours: ClassVar[bool] = True
    k_v: float = 1.0
    k_c: float = 1.0
    k_eps: float = 0.6
    k_omega: float = 2.0
    separation_m: float = 1.0
    still_mps: float = 0.02

    def desired_velocity(self, pose: Pose, ref: SlotReference) -> tuple[float, float]:
        """u, world frame (m/s)."""
        vx, vy = ref.group_velocity
        ux, uy = self.k_v * vx, self.k_v * vy
        for nx, ny in ref.neighbours:
            rx, ry = nx - pose.x, ny - pose.y        # from this robot to the neighbour
            r = math.hypot(rx, ry)
            if 1e-9 < r < self.separation_m:
                push = self.k_c * (self.separation_m - r) / r
                ux -= push * rx
                uy -= push * ry
        ux += self.k_eps * (ref.pose.x - pose.x)
        uy += self.k_eps * (ref.pose.y - pose.y)
        return ux, uy

    def compute(self, pose: Pose, ref: SlotReference, limits: MotionLimits) -> tuple[float, float]:
        ux, uy = self.desired_velocity(pose, ref)
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        v = ux * c + uy * s
        if math.hypot(ux, uy) > self.still_mps:
            e_phi = wrap_angle(math.atan2(uy, ux) - pose.yaw)
        else:
            e_phi = wrap_angle(ref.pose.yaw - pose.yaw)
        return (clamp(v, limits.v_min_mps, limits.v_max_mps),
                clamp(self.k_omega * e_phi, -limits.omega_max_radps, limits.omega_max_radps))
