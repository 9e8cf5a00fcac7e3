"""`PoseFusion`: dead reckoning from wheel odometry, corrected by GPS (and camera) fixes with S11.

Between fixes the pose is propagated by the odometry increments.  Its variance grows with
the distance travelled (wheel noise, a random walk) and with the square of that distance
times the heading variance: a heading error acts as a bias until the next fix, so the
position error it causes grows linearly with distance, not with its square root.  At each fix the propagated
position (variance d_odo), the GPS fix (d_gps) and, when given, the camera fix (d_cam)
are combined by inverse-variance weights.  Heading is propagated by odometry and corrected,
the same way, by the course over ground between two GPS fixes when the robot drives
straight far enough for that course to be informative, and by the camera's heading.

The camera fix (the robot seen from above in a drone frame), and the leader's SLAM fix from
the station's lidar SLAM, arrive late: the frame was
taken ``stamp_s`` ago and went through the station.  It is compared with the pose the
robot had at that instant (a short history of odometry-propagated poses is kept), and the
weighted innovation is applied to the current pose.  A fix whose innovation is beyond
``camera_gate_sigma`` standard deviations is refused (a misread marker must not teleport
the robot).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from agents.geometry import Pose, wrap_angle
from agents.localisation.inverse_variance import fuse


ESTIMATORS = ("inverse_variance", "ekf")


@dataclass(frozen=True)
class FusionParams:
    """Config: ``fusion``.  Noise model of the odometry as random walks: the 1-sigma error grows with the square
    root of the distance (m per sqrt(m)) and of the turn (rad per sqrt(rad)) travelled."""

    odom_dist_std_sqrt_m: float = 0.02
    odom_yaw_std_sqrt_rad: float = 0.02
    odom_yaw_std_sqrt_m: float = 0.005
    initial_std_m: float = 0.2
    initial_yaw_std_rad: float = 0.05
    # Course over ground is used only when the robot drove straight at least this far.
    course_min_distance_m: float = 1.0
    course_max_turn_rad: float = 0.05
    # Camera fixes: how far back the pose history reaches (s) and the innovation gate (sigmas).
    camera_history_s: float = 3.0
    camera_gate_sigma: float = 4.0
    # The EKF gates GPS fixes too; after this many refused in a row it relocks onto them: a filter
    # that grew sure of a wrong pose must have a way back to the GPS.
    gps_relock_after: int = 5
    # Which estimator the agent runs: "ekf" (`agents.localisation.ekf.PoseEkf`, the default: it
    # measured better, docs/localisation.md) or S11's "inverse_variance" fusion (`PoseFusion`).
    estimator: str = "ekf"

    def __post_init__(self) -> None:
        if self.gps_relock_after < 1:
            raise ValueError(f"gps_relock_after must be >= 1, got {self.gps_relock_after}")
        if self.estimator not in ESTIMATORS:
            raise ValueError(f"estimator {self.estimator!r} is not one of {', '.join(ESTIMATORS)}")


@dataclass(frozen=True, slots=True)
class PoseEstimate:
    pose: Pose
    var_xy_m2: float
    var_yaw_rad2: float


class LateFixes:
    """The late fixes' entry points and counters, shared by the estimators: each implements
    ``_late_fix(stamp_s, x_m, y_m, std_m, yaw_rad, yaw_std_rad) -> accepted``."""

    camera_fixes = camera_refused = slam_fixes = slam_refused = 0

    def on_camera_fix(self, stamp_s: float, x_m: float, y_m: float, std_m: float, yaw_rad: float | None = None,
                      yaw_std_rad: float | None = None) -> bool:
        """A camera fix of the robot as it was at ``stamp_s``; returns False if the gate refused it."""
        ok = self._late_fix(stamp_s, x_m, y_m, std_m, yaw_rad, yaw_std_rad)
        self.camera_fixes += ok
        self.camera_refused += not ok
        return ok

    def on_slam_fix(self, stamp_s: float, x_m: float, y_m: float, std_m: float, yaw_rad: float,
                    yaw_std_rad: float) -> bool:
        """The station's lidar SLAM pose of the robot as it was at ``stamp_s``: fused like a camera fix."""
        ok = self._late_fix(stamp_s, x_m, y_m, std_m, yaw_rad, yaw_std_rad)
        self.slam_fixes += ok
        self.slam_refused += not ok
        return ok


class PoseFusion(LateFixes):
    """Stateful estimator; feed it odometry and fixes in time order."""

    def __init__(self, initial: Pose, cfg: FusionParams | None = None):
        self.cfg = cfg = cfg or FusionParams()
        self._pose = initial
        self._var_xy_at_fix = cfg.initial_std_m ** 2
        self._dist_since_fix = 0.0
        self._var_yaw = cfg.initial_yaw_std_rad ** 2
        self._last_odom: tuple[float, float, float] | None = None
        # Course-over-ground bookkeeping: last fix and the turn accumulated since it.
        self._course_anchor: tuple[float, float, float] | None = None  # x, y, variance
        self._turn_since_anchor = 0.0
        self._history: deque[tuple[float, Pose]] = deque()   # (stamp, pose) after each odometry step

    @property
    def _var_xy(self) -> float:
        d = self._dist_since_fix
        return self._var_xy_at_fix + self.cfg.odom_dist_std_sqrt_m ** 2 * d + d * d * self._var_yaw

    @property
    def estimate(self) -> PoseEstimate:
        return PoseEstimate(self._pose, self._var_xy, self._var_yaw)

    def on_odometry(self, x_m: float, y_m: float, yaw_rad: float, stamp_s: float | None = None) -> None:
        """An odometry pose in the drifting odom frame; only its increment is used.  ``stamp_s``
        (the reading's time) lets late camera fixes find the pose they saw."""
        self._on_odometry(x_m, y_m, yaw_rad)
        if stamp_s is not None:
            h = self._history
            h.append((stamp_s, self._pose))
            while h and h[0][0] < stamp_s - self.cfg.camera_history_s:
                h.popleft()

    def _on_odometry(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        if self._last_odom is None:
            self._last_odom = (x_m, y_m, yaw_rad)
            return
        px, py, pyaw = self._last_odom
        self._last_odom = (x_m, y_m, yaw_rad)
        c, s = math.cos(pyaw), math.sin(pyaw)
        dx, dy = x_m - px, y_m - py
        ds = c * dx + s * dy                      # forward distance in the body frame
        dyaw = wrap_angle(yaw_rad - pyaw)
        p = self._pose
        heading = p.yaw + 0.5 * dyaw
        self._pose = Pose(p.x + ds * math.cos(heading), p.y + ds * math.sin(heading), wrap_angle(p.yaw + dyaw))
        cfg = self.cfg
        self._var_yaw += cfg.odom_yaw_std_sqrt_rad ** 2 * abs(dyaw) + cfg.odom_yaw_std_sqrt_m ** 2 * abs(ds)
        self._dist_since_fix += abs(ds)
        self._turn_since_anchor += abs(dyaw)

    def on_position_fix(self, x_m: float, y_m: float, std_m: float, camera: tuple[float, float, float] | None = None) -> None:
        """A GPS fix (world frame), optionally with a camera fix ``(x_m, y_m, std_m)`` of the same instant."""
        values = [(self._pose.x, self._pose.y), (x_m, y_m)]
        variances = [self._var_xy, std_m * std_m]
        if camera is not None:
            values.append(camera[:2])
            variances.append(camera[2] ** 2)
        (fx, fy), var = fuse(values, variances)
        self._correct_heading_from_course(x_m, y_m, std_m * std_m)
        self._pose = Pose(float(fx), float(fy), self._pose.yaw)
        self._var_xy_at_fix = var
        self._dist_since_fix = 0.0

    def _late_fix(self, stamp_s: float, x_m: float, y_m: float, std_m: float, yaw_rad: float | None,
                  yaw_std_rad: float | None) -> bool:
        then = self._pose_at(stamp_s)
        var = self._var_xy
        dx, dy = x_m - then.x, y_m - then.y
        if dx * dx + dy * dy > self.cfg.camera_gate_sigma ** 2 * (var + std_m * std_m):
            return False
        (cx, cy), new_var = fuse([(0.0, 0.0), (dx, dy)], [var, std_m * std_m])
        d_yaw = 0.0
        if yaw_rad is not None and yaw_std_rad is not None:
            innovation = wrap_angle(yaw_rad - then.yaw)
            if innovation * innovation <= self.cfg.camera_gate_sigma ** 2 * (self._var_yaw + yaw_std_rad ** 2):
                (d_yaw,), self._var_yaw = fuse([(0.0,), (innovation,)], [self._var_yaw, yaw_std_rad ** 2])
                d_yaw = float(d_yaw)
        p = self._pose
        self._pose = Pose(p.x + float(cx), p.y + float(cy), wrap_angle(p.yaw + d_yaw))
        # Shift the history the same way, so that the next late fix compares against corrected poses.
        self._history = deque((t, Pose(q.x + float(cx), q.y + float(cy), wrap_angle(q.yaw + d_yaw)))
                              for t, q in self._history)
        self._var_xy_at_fix = new_var
        self._dist_since_fix = 0.0
        return True

    def _pose_at(self, stamp_s: float) -> Pose:
        """The pose at ``stamp_s``, interpolated in the history; its ends (or the current pose) outside it."""
        h = self._history
        if not h:
            return self._pose
        if stamp_s <= h[0][0]:
            return h[0][1]
        prev_t, prev = h[0]
        for t, q in h:
            if t >= stamp_s:
                a = (stamp_s - prev_t) / (t - prev_t) if t > prev_t else 1.0
                return Pose(prev.x + a * (q.x - prev.x), prev.y + a * (q.y - prev.y),
                            wrap_angle(prev.yaw + a * wrap_angle(q.yaw - prev.yaw)))
            prev_t, prev = t, q
        return self._pose

    def _correct_heading_from_course(self, x_m: float, y_m: float, var_fix: float) -> None:
        anchor = self._course_anchor
        if anchor is None or self._turn_since_anchor > self.cfg.course_max_turn_rad:
            self._course_anchor = (x_m, y_m, var_fix)
            self._turn_since_anchor = 0.0
            return
        ax, ay, avar = anchor
        dist = math.hypot(x_m - ax, y_m - ay)
        if dist < self.cfg.course_min_distance_m:
            return
        course = math.atan2(y_m - ay, x_m - ax)
        innovation = wrap_angle(course - self._pose.yaw)
        if abs(innovation) > math.pi / 2:   # reversing: the course is the heading's opposite
            self._course_anchor = (x_m, y_m, var_fix)
            self._turn_since_anchor = 0.0
            return
        var_course = (avar + var_fix) / (dist * dist)
        (correction,), var = fuse([(0.0,), (innovation,)], [self._var_yaw, var_course])
        self._pose = Pose(self._pose.x, self._pose.y, wrap_angle(self._pose.yaw + float(correction)))
        self._var_yaw = var
        self._course_anchor = (x_m, y_m, var_fix)
        self._turn_since_anchor = 0.0
