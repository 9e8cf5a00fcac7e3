"""The parameters of the station's SLAM of the leader (`fleetd.station.leader_slam`): which
scans it takes, and how its pose is weighed when it goes back to the leader as a fix."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from fleetd.slam.graph_slam import SlamParams


@dataclass(frozen=True)
class LeaderSlamParams:
    """Config: ``slam``."""

    enabled: bool = True
    send_fixes: bool = True                   # the SLAM pose goes back to the leader's agent
    gnss_priors: bool = True                  # the leader's GPS fixes anchor the SLAM's map frame
    min_step_m: float = field(default=0.3, metadata={"gt": 0})
    min_step_rad: float = field(default=math.radians(10), metadata={"gt": 0})
    max_interval_s: float = field(default=2.0, metadata={"gt": 0})   # a scan at least this often, even standing
    drift_frac: float = field(default=0.02, metadata={"ge": 0})       # of the path since the last closure
    graph: SlamParams = SlamParams(keyframe_m=0.25, use_range_m=30.0)
