"""SLAM of the leader's 2D lidar on the station (S4; algorithm layer).

Built so far: the log-odds occupancy grid with free space along each beam (`log_odds`) and
the correlative scan-to-map matcher (`scan_match`), both tested on synthetic scans with known
poses.  Not built yet (issue 12): the pose graph with loop closures, the runs on the real
lidar logs, and the station's use of the map for planning (today the planning layer is
`fleetd.mapping.local_layer`, which counts returns).

Belongs here: pure algorithms fed with scans and poses or odometry increments.  Not here: where
the scans come from (the station's components) or files of recorded logs (`fleetd.datasets`).
"""
LAYER = "algorithm"
