"""The station's SLAM of the leader (`LeaderSlam`) fed with forwarded scans: the GPS fixes they
carry anchor its map frame to the world, its stated 1-sigma stays bounded, and it sends a fix
per stretch over which its error is one (not two a second of the same error)."""
import math

import numpy as np

from agents.wire.messages import GnssPosition, LidarScan, Pose2D
from fleetd.slam.leader import LeaderSlamParams
from fleetd.slam.odometry_noise import OdometryNoise, integrate, noisy_increments
from fleetd.station.leader_slam import LeaderSlam
from fleetd.slam.se2 import compose

from . import ring_world


def run(gnss_std_m: float | None, start_error=(1.5, -1.0, math.radians(5))):
    poses = ring_world.drive()[:120]
    rng = np.random.default_rng(5)
    odom = integrate((0.0, 0.0, 0.0), noisy_increments(poses, OdometryNoise(), rng))   # its own frame
    slam = LeaderSlam(LeaderSlamParams(gnss_priors=gnss_std_m is not None))
    believed = compose(poses[0], start_error)
    steps = []
    for k, (p, o) in enumerate(zip(poses, odom)):
        gnss = None
        if gnss_std_m is not None and k % 2 == 0:       # a fix every other scan, at the scan's place
            gnss = GnssPosition(stamp_s=float(k), x_m=p[0] + rng.normal(0, gnss_std_m),
                                y_m=p[1] + rng.normal(0, gnss_std_m), std_m=gnss_std_m)
        ranges = ring_world.scan(p, rng)
        scan = LidarScan(stamp_s=float(k), robot_id="leader", angle_min_rad=float(ring_world.ANGLES[0]),
                         angle_increment_rad=float(ring_world.ANGLES[1] - ring_world.ANGLES[0]),
                         range_max_m=ring_world.RANGE_MAX, ranges_m=tuple(float(r) for r in ranges),
                         odom=Pose2D(x_m=o[0], y_m=o[1], yaw_rad=o[2]), gnss=gnss)
        steps.append(slam.on_scan(scan, believed, [], 0.5))
    error = [math.hypot(s.pose[0] - p[0], s.pose[1] - p[1]) for s, p in zip(steps, poses)]
    return slam, steps, np.array(error)


def test_forwarded_gps_fixes_anchor_the_map_frame_and_bound_its_sigma():
    alone, steps_alone, error_alone = run(None)
    anchored, steps, error = run(1.0)
    assert anchored.slam.gnss_priors == 60 and alone.slam.graph.prior_count == 0
    assert error_alone[-20:].mean() > 1.5                       # the wrong start, carried along
    assert error[-20:].mean() < 0.4
    # unanchored the 1-sigma grows with the path since a closure (2 % of it) over the start's 0.5 m;
    # anchored it is bounded by what averaging 1 m fixes leaves, and still covers the error
    assert max(s.std_m for s in steps_alone) > 1.0
    assert max(s.std_m for s in steps[20:]) < 0.6
    sigma = np.array([s.std_m for s in steps[20:]])
    assert np.mean((error[20:] / sigma) ** 2) < 4.0          # 2-D error: 2 on average if the sigma is right
    # anchored, its errors are the anchor's over a stretch: a fix a stretch (~15 m here) or after a closure
    fixes = [s.fix for s in steps if s.fix is not None]
    assert len([s for s in steps_alone if s.fix is not None]) > 100 and 3 <= len(fixes) <= 20
    assert all(f.std_m == s.std_m for f, s in zip(fixes, [s for s in steps if s.fix is not None]))
