"""`PoseEkf`: an extended Kalman filter over the unicycle state (x, y, yaw), beside S11's fusion.

The state is the robot's world pose (ENU metres, radians) with its 3 x 3 covariance P.

* **Motion model: the wheel odometry.**  Each odometry reading's increment from the previous one
  (forward distance ds, turn dθ, in the odometry's own drifting frame) moves the state:
  x += ds cos(yaw + dθ/2), y += ds sin(yaw + dθ/2), yaw += dθ.  Its noise is the same random
  walks `FusionParams` describes (σ²_ds = a²|ds|, σ²_dθ = b²|dθ| + c²|ds|), propagated through
  the model's Jacobians, so P's cross terms carry how a heading error moves the position.
* **Measurements**: GPS fixes (x, y), and the late ones, camera fixes and the leader's SLAM
  fixes (x, y and yaw), each with its 1-sigma; an innovation whose Mahalanobis distance is
  beyond ``camera_gate_sigma`` (same parameter as S11's gate) is refused.  After
  ``gps_relock_after`` GPS fixes refused in a row the filter relocks: its position covariance
  grows by the last fix's innovation (and its heading's to the initial one) and the fix is taken,
  so a filter that grew sure of a wrong pose (a drifting SLAM frame, a misread marker taken
  early) comes back to its GPS instead of refusing it for good.
* **Late measurements at their own time.**  The filter keeps ``camera_history_s`` of its inputs
  with the state after each.  A fix stamped t is applied to the state as it was at t, and the
  inputs since are replayed on top, so a fix that went through the drone and the station
  corrects the present as the past measurement it is (older than the history: at its start).

The same interface as `PoseFusion` (`on_odometry`, `on_position_fix`, `on_camera_fix`,
`on_slam_fix`, `estimate` and the counters), so the agent takes either (``fusion.estimator``).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from agents.geometry import Pose, wrap_angle
from agents.localisation.fusion import FusionParams, LateFixes, PoseEstimate


@dataclass
class _Entry:
    stamp_s: float
    kind: str                  # "odometry", "fix" or "relock" (a GPS fix taken past the gate)
    data: tuple
    x: np.ndarray              # the state after this input
    P: np.ndarray


class PoseEkf(LateFixes):
    def __init__(self, initial: Pose, cfg: FusionParams | None = None):
        self.cfg = cfg = cfg or FusionParams()
        self.x = np.array([initial.x, initial.y, initial.yaw], float)
        self.P = np.diag([cfg.initial_std_m ** 2, cfg.initial_std_m ** 2, cfg.initial_yaw_std_rad ** 2])
        self._last_odom: tuple[float, float, float] | None = None
        self._history: deque[_Entry] = deque()
        self._now: float | None = None
        self.gps_refused = 0
        self.gps_relocks = 0
        self._gps_refused_run = 0

    @property
    def estimate(self) -> PoseEstimate:
        var_xy = 0.5 * float(self.P[0, 0] + self.P[1, 1])
        return PoseEstimate(Pose(float(self.x[0]), float(self.x[1]), wrap_angle(float(self.x[2]))),
                            var_xy, float(self.P[2, 2]))

    # -- inputs ---------------------------------------------------------------------------
    def on_odometry(self, x_m: float, y_m: float, yaw_rad: float, stamp_s: float | None = None) -> None:
        """An odometry pose in the drifting odom frame; only its increment is used."""
        if self._last_odom is None:
            self._last_odom = (x_m, y_m, yaw_rad)
            return
        px, py, pyaw = self._last_odom
        self._last_odom = (x_m, y_m, yaw_rad)
        c, s = math.cos(pyaw), math.sin(pyaw)
        ds = c * (x_m - px) + s * (y_m - py)
        dth = wrap_angle(yaw_rad - pyaw)
        self.x, self.P = self._predict(self.x, self.P, ds, dth)
        self._record(stamp_s, "odometry", (ds, dth))

    def on_position_fix(self, x_m: float, y_m: float, std_m: float, camera=None) -> None:
        """A GPS fix (world frame) of the present; ``camera`` (x, y, std) of the same instant, if any."""
        xy = np.array([x_m, y_m])
        ok, self.x, self.P = self._update(self.x, self.P, xy, std_m, None, None)
        kind = "fix"
        self._gps_refused_run = 0 if ok else self._gps_refused_run + 1
        if self._gps_refused_run >= self.cfg.gps_relock_after:
            ok, self.x, self.P = self._relock(self.x, self.P, xy, std_m)
            self.gps_relocks += ok
            self._gps_refused_run = 0
            kind = "relock"
        self.gps_refused += not ok
        self._record(self._now, kind, (x_m, y_m, std_m, None, None))
        if camera is not None:
            self.on_camera_fix(self._now if self._now is not None else 0.0, camera[0], camera[1], camera[2])

    # -- the filter -----------------------------------------------------------------------
    def _predict(self, x: np.ndarray, P: np.ndarray, ds: float, dth: float) -> tuple[np.ndarray, np.ndarray]:
        """The state moved by (ds, dθ), and P' = F P Fᵀ + G diag(σ²_ds, σ²_dθ) Gᵀ with the model's
        Jacobians F (by the state) and G (by ds, dθ), written out element by element: the agent
        runs this at its odometry's rate, and numpy's 3 x 3 products cost ten times more."""
        cfg = self.cfg
        h = float(x[2]) + 0.5 * dth
        c, s = math.cos(h), math.sin(h)
        a, b = -ds * s, ds * c                    # F = [[1, 0, a], [0, 1, b], [0, 0, 1]]
        u, w = 0.5 * a, 0.5 * b                   # G = [[c, u], [s, w], [0, 1]]
        var_ds = cfg.odom_dist_std_sqrt_m ** 2 * abs(ds)
        var_dth = cfg.odom_yaw_std_sqrt_rad ** 2 * abs(dth) + cfg.odom_yaw_std_sqrt_m ** 2 * abs(ds)
        (p00, p01, p02), (_, p11, p12), (_, _, p22) = P.tolist()
        r00, r01, r02 = p00 + a * p02, p01 + a * p12, p02 + a * p22      # rows of F P
        r11, r12 = p11 + b * p12, p12 + b * p22
        n00 = r00 + a * r02 + var_ds * c * c + var_dth * u * u
        n01 = r01 + b * r02 + var_ds * c * s + var_dth * u * w
        n02 = r02 + var_dth * u
        n11 = r11 + b * r12 + var_ds * s * s + var_dth * w * w
        n12 = r12 + var_dth * w
        n22 = p22 + var_dth
        nx = np.array([float(x[0]) + ds * c, float(x[1]) + ds * s, wrap_angle(float(x[2]) + dth)])
        return nx, np.array([[n00, n01, n02], [n01, n11, n12], [n02, n12, n22]])

    def _update(self, x, P, xy: np.ndarray, std_m: float, yaw: float | None, yaw_std: float | None):
        """One measurement of (x, y) and, with ``yaw``, the heading; (accepted, x, P)."""
        if yaw is not None and yaw_std is not None:
            H = np.eye(3)
            z_minus = np.array([xy[0] - x[0], xy[1] - x[1], wrap_angle(yaw - x[2])])
            R = np.diag([std_m ** 2, std_m ** 2, yaw_std ** 2])
        else:
            H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
            z_minus = xy - x[:2]
            R = np.eye(2) * std_m ** 2
        S = H @ P @ H.T + R
        Sinv = np.linalg.inv(S)
        # the gate on the position part, as S11's: within camera_gate_sigma of the predicted spread
        d2 = float(z_minus[:2] @ np.linalg.inv(S[:2, :2]) @ z_minus[:2])
        if d2 > self.cfg.camera_gate_sigma ** 2:
            return False, x, P
        K = P @ H.T @ Sinv
        nx = x + K @ z_minus
        nx[2] = wrap_angle(float(nx[2]))
        IKH = np.eye(3) - K @ H
        nP = IKH @ P @ IKH.T + K @ R @ K.T          # Joseph form: stays symmetric positive
        return True, nx, nP

    def _relock(self, x, P, xy: np.ndarray, std_m: float):
        """Take a GPS fix the gate refused: the position's covariance grown by its innovation."""
        innovation = xy - x[:2]
        P = P.copy()
        P[:2, :2] += np.outer(innovation, innovation) + np.eye(2) * std_m ** 2
        P[2, 2] = max(P[2, 2], self.cfg.initial_yaw_std_rad ** 2)
        return self._update(x, P, xy, std_m, None, None)

    def _late_fix(self, stamp_s: float, x_m: float, y_m: float, std_m: float, yaw_rad, yaw_std_rad) -> bool:
        data = (x_m, y_m, std_m, yaw_rad, yaw_std_rad)
        h = self._history
        # the last input at or before the fix's time: the state the fix saw
        k = len(h)
        while k > 0 and h[k - 1].stamp_s > stamp_s:
            k -= 1
        if k == len(h):
            ok, self.x, self.P = self._update(self.x, self.P, np.array([x_m, y_m]), std_m, yaw_rad, yaw_std_rad)
            if ok:
                self._record(stamp_s, "fix", data)
            return ok
        if k > 0:
            x, P = h[k - 1].x, h[k - 1].P
        else:
            x, P = h[0].x, h[0].P                  # older than the history: at its start
            k = 1
        ok, x, P = self._update(x, P, np.array([x_m, y_m]), std_m, yaw_rad, yaw_std_rad)
        if not ok:
            return False
        later = list(h)[k:]
        for _ in range(len(h) - k):
            h.pop()
        h.append(_Entry(stamp_s, "fix", data, x, P))
        for e in later:                            # replay what came after, on the corrected past
            if e.kind == "odometry":
                x, P = self._predict(x, P, *e.data)
            elif e.kind == "relock":
                _, x, P = self._relock(x, P, np.array(e.data[:2]), e.data[2])
            else:
                _, x, P = self._update(x, P, np.array(e.data[:2]), e.data[2], e.data[3], e.data[4])
            h.append(_Entry(e.stamp_s, e.kind, e.data, x, P))
        self.x, self.P = x, P
        return True

    def _record(self, stamp_s: float | None, kind: str, data: tuple) -> None:
        if stamp_s is None:
            return
        self._now = stamp_s
        h = self._history
        h.append(_Entry(stamp_s, kind, data, self.x, self.P))    # the filter never changes an array in place
        while h and h[0].stamp_s < stamp_s - self.cfg.camera_history_s:
            h.popleft()
