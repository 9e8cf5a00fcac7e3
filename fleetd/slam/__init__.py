"""SLAM of the leader's 2D lidar on the station (S4; algorithm layer).

Built so far: the log-odds occupancy grid with free space along each beam (`log_odds`).  Not
built yet (issue 12): scan-to-map matching, the pose graph with loop closures, and the
station's use of the map for planning (today the planning layer is
`fleetd.mapping.local_layer`, which counts returns).

Belongs here: pure algorithms fed with scans and poses or odometry increments.  Not here: where
the scans come from (the station's components) or files of recorded logs (`fleetd.datasets`).
"""
LAYER = "algorithm"
