"""Dynamic Window Approach for the leader (S7): the tracking command, bent round what the lidar sees.

Fox, Burgard & Thrun (1997).  Each tick, the velocities reachable within one control period
from the current (v, omega) under the acceleration limits form the *dynamic window*; each
sampled pair is rolled out as an arc for ``horizon_s``; its *free length* is how far along
it the robot gets before coming within ``robot_radius_m + margin_m`` of a lidar return.  A
pair whose speed cannot be braked to zero within that length (v² > 2 a free) is
inadmissible.  Among the rest the score prefers, with weights:

* **tracking**: closeness to the command the tracking law wants (it follows the global
  trajectory), normalised by the window;
* **heading**: how well the arc's end faces the reference point, (1 + cos)/2;
* **clearance**: the free length, up to ``clearance_cap_m``;
* **velocity**: forward speed over the limit, so that the robot keeps moving round an
  obstacle instead of waiting in front of it.

When no pair is admissible the robot stops (v = 0) and turns toward the reference in place
if that is safe.  Inside the margin (pushed, or a return seen late) the heading term faces away
from the nearest return and along it toward the reference instead (`_escape_point`), and the
tracking term is dropped, until it is out: facing the reference there, every arc forward may
come closer, and it would turn on the spot for good.  Returns are points in the robot's frame
(x ahead, y left), metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DwaParams:
    """The dynamic window's robot, limits, sampling and objective weights (m, s, rad); config: ``control.dwa``."""

    robot_radius_m: float = 0.3
    margin_m: float = 0.15
    a_max_mps2: float = 1.0
    alpha_max_radps2: float = 3.0
    period_s: float = 0.04
    horizon_s: float = 2.0
    v_samples: int = 7
    omega_samples: int = 15
    w_tracking: float = 0.2
    w_heading: float = 0.5
    w_clearance: float = 0.8
    w_velocity: float = 0.3
    clearance_cap_m: float = 2.0


@dataclass(frozen=True)
class DwaChoice:
    v: float
    omega: float
    clearance_m: float
    admissible: int          # pairs of the window that were safe
    blocked: bool            # nothing safe: stopped


def arc_points(v: float, omega: float, horizon_s: float, n: int) -> np.ndarray:
    """(n, 2) points along the arc from the robot (its frame), at equal times up to ``horizon_s``."""
    t = np.linspace(horizon_s / n, horizon_s, n)
    if abs(omega) < 1e-6:
        return np.column_stack([v * t, np.zeros(n)])
    r = v / omega
    return np.column_stack([r * np.sin(omega * t), r * (1.0 - np.cos(omega * t))])


def choose(desired: tuple[float, float], current: tuple[float, float], target_xy: tuple[float, float],
           returns_xy: np.ndarray, v_limits: tuple[float, float], omega_max: float, cfg: DwaParams) -> DwaChoice:
    """The (v, omega) to command; ``target_xy`` is the reference point in the robot's frame."""
    v_d, w_d = desired
    v0, w0 = current
    dv, dw = cfg.a_max_mps2 * cfg.period_s, cfg.alpha_max_radps2 * cfg.period_s
    v_lo, v_hi = max(v_limits[0], v0 - dv), min(v_limits[1], v0 + dv)
    w_lo, w_hi = max(-omega_max, w0 - dw), min(omega_max, w0 + dw)
    if v_lo > v_hi:          # the current speed is outside the limits: brake toward them
        v_lo = v_hi = min(max(v0, v_limits[0]), v_limits[1])
    vs = np.unique(np.append(np.linspace(v_lo, v_hi, cfg.v_samples), np.clip(v_d, v_lo, v_hi)))
    ws = np.unique(np.append(np.linspace(w_lo, w_hi, cfg.omega_samples), np.clip(w_d, w_lo, w_hi)))
    pts = np.asarray(returns_xy, float).reshape(-1, 2)
    safe_r = cfg.robot_radius_m + cfg.margin_m
    # Only returns within an arc's reach (the window's top speed over the horizon) plus the
    # margin can stop one; the rest cannot change the choice and are not measured.
    reach = max(abs(v_lo), abs(v_hi)) * cfg.horizon_s + safe_r + 1e-6
    near = pts[pts[:, 0] ** 2 + pts[:, 1] ** 2 < reach * reach]
    n = max(8, int(cfg.horizon_s / 0.1))
    # every (v, omega) pair of the window at once: P pairs, n points along each arc
    V, W = (a.ravel() for a in np.meshgrid(vs, ws, indexing="ij"))
    t = np.linspace(cfg.horizon_s / n, cfg.horizon_s, n)
    turning = np.abs(W) > 1e-6
    safe_w = np.where(turning, W, 1.0)
    ang = safe_w[:, None] * t[None, :]
    ax = np.where(turning[:, None], (V / safe_w)[:, None] * np.sin(ang), V[:, None] * t[None, :])
    ay = np.where(turning[:, None], (V / safe_w)[:, None] * (1.0 - np.cos(ang)), 0.0)
    d_now = float(np.hypot(near[:, 0], near[:, 1]).min()) if len(near) else math.inf
    # already inside the margin (pushed, or a late return): an arc may not get any closer
    limit_r = safe_r if d_now >= safe_r else d_now - 1e-3
    free = np.full(len(V), cfg.clearance_cap_m)
    if len(near):
        d2 = ((ax[..., None] - near[:, 0]) ** 2 + (ay[..., None] - near[:, 1]) ** 2).min(axis=2)   # (P, n)
        hit = d2 < limit_r * limit_r if limit_r > 0 else np.zeros_like(d2, bool)
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
        free = np.where((first >= 0) & (np.abs(V) > 1e-9), np.abs(V) * t[np.maximum(first, 0)], free)
    ok = V * V <= 2.0 * cfg.a_max_mps2 * np.maximum(free - 0.05, 0.0)
    admissible = int(ok.sum())
    escaping = admissible and d_now < safe_r
    if escaping:          # the tracking law's wish is what brought it here: not followed
        target_xy = _escape_point(near, target_xy)
    if admissible:
        v_span, w_span = max(v_hi - v_lo, 1e-3), max(w_hi - w_lo, 1e-3)
        bearing = np.arctan2(target_xy[1] - ay[:, -1], target_xy[0] - ax[:, -1])
        w_tracking = 0.0 if escaping else cfg.w_tracking
        score = (-w_tracking * (np.abs(V - v_d) / v_span + np.abs(W - w_d) / w_span)
                 + cfg.w_heading * 0.5 * (1.0 + np.cos(bearing - W * cfg.horizon_s))
                 + cfg.w_clearance * np.minimum(free, cfg.clearance_cap_m) / cfg.clearance_cap_m
                 + cfg.w_velocity * V / max(abs(v_limits[1]), 1e-3))
        score[~ok] = -np.inf
        i = int(np.argmax(score))
        best, best_clear = (float(V[i]), float(W[i])), float(free[i])
    else:
        best, best_clear = None, 0.0
    if best is None:
        # nothing safe: stop, and turn toward the reference if turning on the spot is safe
        clear = len(near) == 0 or np.hypot(near[:, 0], near[:, 1]).min() > safe_r
        turn = math.atan2(target_xy[1], target_xy[0])
        w = float(np.clip(2.0 * turn, w_lo, w_hi)) if clear else 0.0
        return DwaChoice(max(0.0, v0 - dv) if v0 > 0 else min(0.0, v0 + dv), w, 0.0, 0, True)
    return DwaChoice(best[0], best[1], best_clear, admissible, False)


def _escape_point(near: np.ndarray, target_xy: tuple[float, float]) -> tuple[float, float]:
    """Where to face inside the margin: away from the nearest return and along it toward the
    target, 45 degrees between (robot frame, 1 m out)."""
    p = near[int(np.argmin(near[:, 0] ** 2 + near[:, 1] ** 2))]
    away = -p / max(float(np.hypot(*p)), 1e-9)
    t = np.asarray(target_xy, float) / max(float(np.hypot(*target_xy)), 1e-9)
    along = t - float(t @ away) * away
    if float(np.hypot(*along)) < 1e-6:             # the target in line with the return: either side
        along = np.array([-away[1], away[0]])
    e = away + along / float(np.hypot(*along))
    e /= float(np.hypot(*e))
    return float(e[0]), float(e[1])


def scan_points(angle_min: float, increment: float, ranges, range_max: float) -> np.ndarray:
    """A scan's returns as (N, 2) points in the robot's frame (beams with no return dropped)."""
    r = np.asarray(ranges, float)
    k = np.nonzero(np.isfinite(r) & (r < range_max))[0]
    a = angle_min + k * increment
    return np.column_stack([r[k] * np.cos(a), r[k] * np.sin(a)])
