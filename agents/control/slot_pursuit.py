"""Slot pursuit: drive to a possibly moving slot by chasing a carrot point ahead of it.

The carrot is the slot position moved ``lookahead_s * v_ref`` along the slot's heading
(so a slot that moves is chased from behind and the robot lines up with it; a still slot
is approached directly).  Then

    v     = v_ref * cos(e_psi) + k_v * e_x      (e_x: along-track error to the slot, body frame)
    omega = omega_ref + k_omega * e_psi         (e_psi: bearing of the carrot minus the heading)

and, within ``arrive_m`` of a still slot, the robot turns to the slot's heading and only
creeps (forwards or backwards, at most ``creep_mps``) to cancel the along-track error.
This is the go-to-slot law of the first release; the thesis's tracking law (S8) and the
tactical laws (S14) come beside it as further `Controller`s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from agents.control.law import MotionLimits, SlotReference, clamp, register
from agents.geometry import Pose, wrap_angle


@register("slot_pursuit")
@dataclass(frozen=True)
class SlotPursuit:
    k_v: float = 0.8
    k_omega: float = 2.0
    lookahead_s: float = 1.0
    # Within this distance of a still slot the robot turns to the slot's heading and only
    # creeps along its axis: chasing a point this close, inside the localisation noise,
    # would make it spin on the spot.
    arrive_m: float = 0.15
    creep_mps: float = 0.1
    still_mps: float = 0.02

    def compute(self, pose: Pose, ref: SlotReference, limits: MotionLimits) -> tuple[float, float]:
        slot = ref.pose
        still = abs(ref.v_ref_mps) < self.still_mps
        dx, dy = slot.x - pose.x, slot.y - pose.y
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        e_x = c * dx + s * dy
        if still and math.hypot(dx, dy) < self.arrive_m:
            creep = min(self.creep_mps, limits.v_max_mps)
            omega = self.k_omega * wrap_angle(slot.yaw - pose.yaw)
            return clamp(self.k_v * e_x, -creep, creep), clamp(omega, -limits.omega_max_radps, limits.omega_max_radps)
        lead = self.lookahead_s * ref.v_ref_mps
        cx, cy = slot.x + lead * math.cos(slot.yaw), slot.y + lead * math.sin(slot.yaw)
        e_psi = wrap_angle(math.atan2(cy - pose.y, cx - pose.x) - pose.yaw)
        v = ref.v_ref_mps * math.cos(e_psi) + self.k_v * e_x
        # Never drive fast while facing away from the carrot.
        v *= max(0.0, math.cos(e_psi))
        omega = ref.omega_ref_radps + self.k_omega * e_psi
        return (clamp(v, limits.v_min_mps, limits.v_max_mps),
                clamp(omega, -limits.omega_max_radps, limits.omega_max_radps))
