"""`LeaderSlam`: S4 on the station, fed with the leader's forwarded scans (component).

Each scan the leader's agent forwards carries its wheel-odometry pose and its fused world
pose at the scan (`LidarScan.odom`, ``.pose``).  The SLAM (`fleetd.slam.graph_slam`) takes
the odometry's increments between the scans it is given; it is given one when the leader
moved ``min_step_m`` or turned ``min_step_rad`` since the last one (scans at keyframe spacing,
as the SLAM wants them, and a bounded CPU cost however fast the lidar runs).  Its map frame
is the world frame: it starts at the leader's fused pose of the first scan.

`on_scan` returns the leader's SLAM pose for every scan (between SLAM scans, the last SLAM
pose moved on by the odometry since) with its 1-sigma (the station integrates the scan into
the planning layer at whichever of it and the leader's own fused pose is the surer), and,
for each scan the SLAM processed and matched, a `SlamFix` for the leader's agent.  The fix's
1-sigma is the match's own, plus ``drift_frac`` of the path since the last loop closure (or
the start), plus the 1-sigma of the leader's pose the map frame started at: without a
closure the SLAM drifts too, and the agent must weigh it so.

The GPS fixes the scans carry (`LidarScan.gnss`) anchor the map frame to the world: each goes
to the SLAM with the next scan it takes, moved on by the odometry between the two, as a prior
on that scan's position (`GraphSlam.add`).  Once anchored, the start's term is replaced by
what averaging the fixes leaves: over a stretch of L metres with ρ fixes per metre, the drift
(``drift_frac`` L) and the fixes' mean error (σ_gps / √(ρL)) balance at
L = (σ_gps / (drift_frac √ρ))^(2/3); the bound b = ``drift_frac`` L is the anchor's 1-sigma, and
the drift since the last closure counts up to b more (1 m GPS at one fix per metre, 2 % drift:
b = 0.27 m).  Anchored, the fix's error is the anchor's over a stretch L: a `SlamFix` goes out
once per L of path (and after each loop closure), not for every matched scan, so that the
agent, which takes each fix as independent, does not average one error as if it were many.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from agents.wire.messages import LidarScan, SlamFix
from fleetd.slam.graph_slam import GraphSlam, MapSnapshot
from fleetd.slam.leader import LeaderSlamParams
from fleetd.slam.log_odds import returns_near
from fleetd.slam.se2 import Pose2, between, compose


GROUP_RADIUS_M = 1.0        # returns this close to another robot of the group are not used


@dataclass(frozen=True)
class SlamStep:
    pose: Pose2                       # the leader's pose at the scan, SLAM-corrected (world frame)
    std_m: float                      # its 1-sigma (inf: the SLAM has not started)
    fix: SlamFix | None               # for the leader's agent, when the SLAM processed and matched this scan


class LeaderSlam:
    def __init__(self, params: LeaderSlamParams = LeaderSlamParams()):
        self.params = params
        self.slam: GraphSlam | None = None
        self._odom_fed: Pose2 | None = None        # odometry pose at the last scan the SLAM took
        self._fed_at = -math.inf
        self._path_m = 0.0                         # odometry path since the last loop closure
        self._anchor_std_m = 0.0
        self._match_var = 0.0
        self._gnss: tuple[float, float, float, Pose2] | None = None   # x, y, std; the odometry pose then
        self._gnss_std_m = 0.0                      # the widest 1-sigma of the fixes used
        self._gnss_fixes = 0
        self._gnss_path_m = 0.0                     # odometry path since the first fix
        self._fix_path_m = math.inf                 # odometry path since the last SlamFix sent
        self.scans_used = 0

    @property
    def pose(self) -> Pose2 | None:
        return None if self.slam is None else self.slam.pose

    def local_map(self, keyframes: int) -> MapSnapshot | None:
        """The SLAM's newest ``keyframes`` keyframes at their poses (world frame), with the 1-sigma of
        its pose now, for S5: its map is drawn from it off the station's thread
        (`MapSnapshot.occupancy`).  None before it has ten."""
        if self.slam is None or len(self.slam.keyframes) < 10:
            return None
        return replace(self.slam.snapshot(last=keyframes), std_m=self._std())

    def on_scan(self, scan: LidarScan, believed: Pose2, robots_xy: list[tuple[float, float]],
                believed_std_m: float = 0.0) -> SlamStep:
        """One scan of the leader, with its believed (fused) pose and that pose's 1-sigma; returns of
        ``robots_xy`` (the group, within 1 m) are not used.  Scans without an odometry pose pass
        through at ``believed``."""
        p = self.params
        if scan.odom is None:
            return SlamStep(believed, math.inf, None)
        odom = (scan.odom.x_m, scan.odom.y_m, scan.odom.yaw_rad)
        if scan.gnss is not None and p.gnss_priors:
            self._gnss = (scan.gnss.x_m, scan.gnss.y_m, scan.gnss.std_m, odom)
        if self.slam is None:
            self.slam = GraphSlam(p.graph, start=believed)
            self._anchor_std_m = believed_std_m          # the map frame is only as right as its start
            return self._feed(scan, odom, (0.0, 0.0, 0.0), robots_xy)
        step = between(self._odom_fed, odom)
        if (math.hypot(step[0], step[1]) < p.min_step_m and abs(step[2]) < p.min_step_rad
                and scan.stamp_s - self._fed_at < p.max_interval_s):
            return SlamStep(compose(self.slam.pose, step), self._std(math.hypot(step[0], step[1])), None)
        return self._feed(scan, odom, step, robots_xy)

    def _feed(self, scan: LidarScan, odom: Pose2, step: Pose2, robots_xy) -> SlamStep:
        p = self.params
        ranges = np.asarray(scan.ranges_m, float)
        angles = scan.angle_min_rad + scan.angle_increment_rad * np.arange(len(ranges))
        guess = compose(self.slam.pose, step)
        ranges = np.where(returns_near(guess, angles, ranges, robots_xy, GROUP_RADIUS_M), np.nan, ranges)
        before = self.slam.loops_accepted
        gnss = self._take_gnss(odom, guess)
        if self._gnss_fixes:
            self._gnss_path_m += math.hypot(step[0], step[1])
        update = self.slam.add(step, angles, ranges, scan.range_max_m * 0.999, gnss=gnss)
        self._odom_fed = odom
        self._fed_at = scan.stamp_s
        self.scans_used += 1
        self._path_m = 0.0 if self.slam.loops_accepted > before else self._path_m + math.hypot(step[0], step[1])
        self._match_var = max(update.covariance[0, 0], update.covariance[1, 1])
        std_m = self._std()
        self._fix_path_m += math.hypot(step[0], step[1])
        stretch = self._anchor_stretch_m()
        # Anchored, the fixes' errors are the anchor's, the same over a stretch: one fix a stretch
        # (and one after each closure) is what the agent can take as independent.
        independent = stretch is None or self._fix_path_m >= stretch or self.slam.loops_accepted > before
        fix = None
        if p.send_fixes and update.matched and independent:
            self._fix_path_m = 0.0
            yaw_std = math.sqrt(update.covariance[2, 2] + (p.drift_frac * self._path_m / 10.0) ** 2)
            x, y, yaw = update.pose
            fix = SlamFix(stamp_s=scan.stamp_s, robot_id=scan.robot_id, x_m=x, y_m=y, std_m=max(std_m, 0.02),
                          yaw_rad=yaw, yaw_std_rad=max(yaw_std, math.radians(0.2)),
                          keyframes=len(self.slam.keyframes), loop_closures=self.slam.loops_accepted)
        return SlamStep(update.pose, std_m, fix)

    def _anchor_stretch_m(self) -> float | None:
        """The stretch L (m) over which the GPS fixes' mean balances the drift; None unanchored."""
        d = self.params.drift_frac
        if not self._gnss_fixes or d <= 0:
            return None
        per_m = self._gnss_fixes / max(self._gnss_path_m, 1.0)
        return (self._gnss_std_m / (d * math.sqrt(per_m))) ** (2.0 / 3.0)

    def _take_gnss(self, odom: Pose2, guess: Pose2) -> tuple[float, float, float] | None:
        """The pending GPS fix moved on to the scan at ``odom`` (guessed at ``guess`` in the map):
        the odometry's step since the fix, turned into the map frame at the SLAM's heading."""
        if self._gnss is None:
            return None
        gx, gy, gstd, odom_then = self._gnss
        self._gnss = None
        self._gnss_std_m = max(self._gnss_std_m, gstd)
        self._gnss_fixes += 1
        dx, dy = odom[0] - odom_then[0], odom[1] - odom_then[1]
        c, s = math.cos(guess[2] - odom[2]), math.sin(guess[2] - odom[2])
        return gx + c * dx - s * dy, gy + s * dx + c * dy, gstd

    def _std(self, extra_path_m: float = 0.0) -> float:
        """1-sigma of the SLAM's position: the last match's, the drift since the last closure, the
        start's; anchored by GPS, the drift at most the GPS's 1-sigma and no start term."""
        d = self.params.drift_frac
        drift = d * (self._path_m + extra_path_m)
        stretch = self._anchor_stretch_m()
        if stretch is not None:
            bound = d * stretch            # the fixes' mean error, and the most drift can add to it
            return math.sqrt(self._match_var + bound ** 2 + min(drift, bound) ** 2)
        return math.sqrt(self._match_var + drift * drift + self._anchor_std_m ** 2)
