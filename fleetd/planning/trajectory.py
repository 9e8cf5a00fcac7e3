"""A time-parameterised reference trajectory (x*, y*, phi*, v*, omega*) along a polyline.

Geometry: straight segments joined by circular fillets.  At each corner the fillet's
tangent length is at most half of the shorter neighbouring segment (so fillets never
overlap) and its chord must be free on the grid (``clear``, when given); a corner too sharp
for any fillet (over ``max_fillet_turn_rad``) is turned on the spot instead.

Timing: along the arc length s, the speed respects v <= v_max, v <= omega_max / kappa on
arcs, and |dv/dt| <= a_max (a forward and a backward pass over a fine grid of s), from
rest at the start to rest at the end and at every on-the-spot turn; those turns run at
the turn-rate limit with the angular acceleration limit.  Then omega = v * kappa.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

Point = tuple[float, float]


@dataclass(frozen=True)
class TrajectoryLimits:
    v_max_mps: float = 0.6
    omega_max_radps: float = 1.0
    a_max_mps2: float = 0.5
    alpha_max_radps2: float = 2.0
    max_fillet_turn_rad: float = math.radians(120)


@dataclass(frozen=True)
class Trajectory:
    """Samples every ``dt_s``: time (s), position (m, world), heading (rad), v (m/s), omega (rad/s)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    omega: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.t[-1])

    @property
    def length_m(self) -> float:
        return float(np.sum(np.hypot(np.diff(self.x), np.diff(self.y))))

    def at(self, t_s: float) -> tuple[float, float, float, float, float]:
        """(x*, y*, phi*, v*, omega*) at ``t_s``, held at the ends."""
        t = min(max(t_s, 0.0), self.duration_s)
        i = min(int(np.searchsorted(self.t, t, side="right")) - 1, len(self.t) - 2)
        a = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        lerp = lambda arr: float(arr[i] + a * (arr[i + 1] - arr[i]))  # noqa: E731
        dyaw = math.remainder(float(self.yaw[i + 1] - self.yaw[i]), math.tau)
        return lerp(self.x), lerp(self.y), math.remainder(float(self.yaw[i]) + a * dyaw, math.tau), lerp(self.v), \
            lerp(self.omega)


@dataclass(frozen=True)
class _Piece:
    """A line (kappa = 0), an arc (kappa != 0) or an on-the-spot turn (length 0, turn != 0)."""

    x: float
    y: float
    yaw: float
    length: float
    kappa: float = 0.0
    turn: float = 0.0


def _pieces(points: list[Point], lim: TrajectoryLimits, clear: Callable[[Point, Point], bool] | None,
            initial_yaw: float | None) -> list[_Piece]:
    pts = [points[0]] + [p for a, p in zip(points[:-1], points[1:]) if math.dist(a, p) > 1e-9]
    out: list[_Piece] = []
    heads = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(pts[:-1], pts[1:])]
    lens = [math.dist(a, b) for a, b in zip(pts[:-1], pts[1:])]
    if initial_yaw is not None and abs(math.remainder(heads[0] - initial_yaw, math.tau)) > 1e-6:
        out.append(_Piece(pts[0][0], pts[0][1], initial_yaw, 0.0, turn=math.remainder(heads[0] - initial_yaw, math.tau)))
    start = pts[0]
    trimmed_in = 0.0
    for k in range(len(heads)):
        trimmed_out, arc = 0.0, None
        if k + 1 < len(heads):
            turn = math.remainder(heads[k + 1] - heads[k], math.tau)
            if 1e-6 < abs(turn) <= lim.max_fillet_turn_rad:
                d = 0.5 * min(lens[k] - trimmed_in, lens[k + 1]) if k + 1 < len(heads) else 0.0
                corner = pts[k + 1]
                while d > 1e-3:
                    p_in = (corner[0] - d * math.cos(heads[k]), corner[1] - d * math.sin(heads[k]))
                    p_out = (corner[0] + d * math.cos(heads[k + 1]), corner[1] + d * math.sin(heads[k + 1]))
                    if clear is None or clear(p_in, p_out):
                        break
                    d *= 0.5
                if d > 1e-3:
                    radius = d / math.tan(abs(turn) / 2.0)
                    trimmed_out = d
                    arc = _Piece(p_in[0], p_in[1], heads[k], radius * abs(turn), math.copysign(1.0 / radius, turn))
            elif abs(turn) > 1e-6:
                arc = _Piece(pts[k + 1][0], pts[k + 1][1], heads[k], 0.0, turn=turn)
        length = lens[k] - trimmed_in - trimmed_out
        if length > 1e-9:
            out.append(_Piece(start[0], start[1], heads[k], length))
        if arc is not None:
            out.append(arc)
            if arc.length > 0:   # the arc ends where the next straight starts
                c = pts[k + 1]
                start = (c[0] + trimmed_out * math.cos(heads[k + 1]), c[1] + trimmed_out * math.sin(heads[k + 1]))
            else:
                start = pts[k + 1]
        else:
            start = pts[k + 1]
        trimmed_in = trimmed_out
    return out


def _speed_profile(s: np.ndarray, cap: np.ndarray, a_max: float, v_start: float = 0.0) -> np.ndarray:
    v = cap.copy()
    v[0] = min(max(v_start, 0.0), cap[0])
    v[-1] = 0.0
    ds = np.diff(s)
    for i in range(1, len(s)):                       # accelerate
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2.0 * a_max * ds[i - 1]))
    for i in range(len(s) - 2, -1, -1):              # brake
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * a_max * ds[i]))
    return v


def plan_trajectory(points: list[Point], lim: TrajectoryLimits = TrajectoryLimits(), dt_s: float = 0.05,
                    clear: Callable[[Point, Point], bool] | None = None, initial_yaw: float | None = None,
                    ds_m: float = 0.02, v_start: float = 0.0) -> Trajectory:
    """The trajectory through ``points`` (world metres), to rest at the end; ``clear(a, b)`` says whether
    a straight chord is free (fillets that would cut into an obstacle shrink).  From rest, the robot
    first turns on the spot from ``initial_yaw``; already moving (``v_start`` > 0, a re-plan), it
    keeps its speed and the tracking law takes up the heading change."""
    if len(points) < 2 or all(math.dist(points[0], p) < 1e-9 for p in points[1:]):
        raise ValueError("a trajectory needs at least two distinct points")
    if min(lim.v_max_mps, lim.omega_max_radps, lim.a_max_mps2, lim.alpha_max_radps2) <= 0:
        raise ValueError("limits must be > 0")
    ts, xs, ys, yaws, vs, ws = [0.0], [points[0][0]], [points[0][1]], [], [max(v_start, 0.0)], [0.0]
    pieces = _pieces(points, lim, clear, initial_yaw if v_start <= 0.0 else None)
    yaws.append(pieces[0].yaw)
    t0 = 0.0
    run: list[_Piece] = []
    first_run = [True]

    def emit(t, x, y, yaw, v, w):
        ts.append(t)
        xs.append(x)
        ys.append(y)
        yaws.append(yaw)
        vs.append(v)
        ws.append(w)

    def flush_run() -> None:
        nonlocal t0
        if not run:
            return
        # sample the run's arc length finely with each sample's pose, curvature and speed cap
        s_list, pose, kap = [0.0], [(run[0].x, run[0].y, run[0].yaw)], [run[0].kappa]
        for p in run:
            n = max(1, int(math.ceil(p.length / ds_m)))
            for j in range(1, n + 1):
                u = p.length * j / n
                if p.kappa == 0.0:
                    pose.append((p.x + u * math.cos(p.yaw), p.y + u * math.sin(p.yaw), p.yaw))
                else:
                    r = 1.0 / p.kappa
                    yaw = p.yaw + u * p.kappa
                    pose.append((p.x + r * (math.sin(yaw) - math.sin(p.yaw)), p.y - r * (math.cos(yaw) - math.cos(p.yaw)),
                                 yaw))
                s_list.append(s_list[-1] + p.length / n)
                kap.append(p.kappa)
        s = np.array(s_list)
        k = np.array(kap)          # k[i]: curvature of the interval (i-1, i)
        # a sample bounds the speed of both intervals it touches
        k_near = np.maximum(np.abs(k), np.abs(np.append(k[1:], k[-1])))
        cap = np.minimum(lim.v_max_mps, lim.omega_max_radps / np.maximum(k_near, 1e-9))
        v = _speed_profile(s, cap, lim.a_max_mps2, v_start if first_run[0] else 0.0)
        first_run[0] = False
        # time at each s sample (trapezoid on 1/v), then resample at dt
        dt_seg = np.diff(s) / np.maximum(0.5 * (v[1:] + v[:-1]), 1e-6)
        t_s = t0 + np.concatenate([[0.0], np.cumsum(dt_seg)])
        t_grid = np.arange(t_s[0] + dt_s, t_s[-1], dt_s)
        arr = np.array(pose)
        for t in list(t_grid) + [t_s[-1]]:
            i = min(int(np.searchsorted(t_s, t, side="right")) - 1, len(t_s) - 2)
            # constant acceleration within the interval: v linear in time, s quadratic
            span = max(t_s[i + 1] - t_s[i], 1e-12)
            tau = t - t_s[i]
            acc = (v[i + 1] - v[i]) / span
            vv = float(v[i] + acc * tau)
            a = min(1.0, (v[i] * tau + 0.5 * acc * tau * tau) / max(s[i + 1] - s[i], 1e-12))
            emit(float(t), float(arr[i, 0] + a * (arr[i + 1, 0] - arr[i, 0])),
                 float(arr[i, 1] + a * (arr[i + 1, 1] - arr[i, 1])),
                 float(arr[i, 2] + a * (arr[i + 1, 2] - arr[i, 2])), vv, vv * float(k[i + 1]))
        t0 = float(t_s[-1])
        run.clear()

    for p in pieces:
        if p.length > 0:
            run.append(p)
            continue
        flush_run()
        # an on-the-spot turn: bang-coast-bang in omega
        turn = abs(p.turn)
        w_peak = min(lim.omega_max_radps, math.sqrt(turn * lim.alpha_max_radps2))
        t_acc = w_peak / lim.alpha_max_radps2
        t_coast = max(0.0, (turn - w_peak * t_acc) / w_peak)
        total = 2 * t_acc + t_coast
        sign = math.copysign(1.0, p.turn)
        for t in list(np.arange(dt_s, total, dt_s)) + [total]:
            if t < t_acc:
                w, ang = lim.alpha_max_radps2 * t, 0.5 * lim.alpha_max_radps2 * t * t
            elif t < t_acc + t_coast:
                w, ang = w_peak, 0.5 * w_peak * t_acc + w_peak * (t - t_acc)
            else:
                tr = total - t
                w, ang = lim.alpha_max_radps2 * tr, turn - 0.5 * lim.alpha_max_radps2 * tr * tr
            emit(t0 + float(t), p.x, p.y, p.yaw + sign * ang, 0.0, sign * w)
        t0 += total
    flush_run()
    yaw = np.unwrap(np.array(yaws))
    return Trajectory(np.array(ts), np.array(xs), np.array(ys), np.array([math.remainder(a, math.tau) for a in yaw]),
                      np.array(vs), np.array(ws))
