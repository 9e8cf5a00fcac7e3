"""The leader's lidar layer: returns become obstacle cells after enough hits, the group is not an obstacle."""
import math

import numpy as np

from fleetd.mapping.local_layer import LocalLayer


def _scan_of_wall(x_wall: float, n: int = 360):
    """Ranges from (0, 0) heading east to a wall x = x_wall spanning |y| <= 2 (inf elsewhere)."""
    angles = -math.pi + np.arange(n) * 2 * math.pi / n
    ranges = np.full(n, np.inf)
    for i, a in enumerate(angles):
        if math.cos(a) > 1e-6:
            r = x_wall / math.cos(a)
            if abs(r * math.sin(a)) <= 2.0:
                ranges[i] = r
    return -math.pi, 2 * math.pi / n, ranges


def test_cells_become_obstacles_after_min_hits_and_are_inflated():
    layer = LocalLayer((40, 40), 0.25, -5.0, -5.0, inflate_m=0.5, min_hits=2)
    a0, inc, r = _scan_of_wall(3.0)
    assert layer.add_scan((0.0, 0.0, 0.0), a0, inc, r, 12.0, []) == 0 and layer.obstacle_cells == 0   # one hit: noise
    v = layer.version
    layer.add_scan((0.0, 0.0, 0.0), a0, inc, r, 12.0, [])
    assert layer.version > v and layer.obstacle_cells > 10
    over = layer.overlay()
    row, col = int((0.0 + 5.0) / 0.25), int((3.0 + 5.0) / 0.25)
    assert over[row, col] and over[row, col - 2]                 # inflated by 0.5 m toward the robot
    assert not over[row, col - 5]
    assert layer.core().sum() < over.sum()


def test_returns_from_the_group_are_not_obstacles():
    layer = LocalLayer((40, 40), 0.25, -5.0, -5.0, inflate_m=0.5, min_hits=1, robot_clearance_m=1.0)
    a0, inc, r = _scan_of_wall(3.0)
    layer.add_scan((0.0, 0.0, 0.0), a0, inc, r, 12.0, [(3.0, 0.0)])   # a follower stands at the wall's middle
    over = layer.overlay()
    row, col = int(5.0 / 0.25), int(8.0 / 0.25)
    mask = layer.lidar_mask()
    assert not mask[row - 2:row + 3, col].any()                      # within 1 m of the robot: skipped
    assert mask[int(6.8 / 0.25), col] and over.any()                 # 1.8 m away: kept


def test_a_false_return_clears_once_the_lidar_sees_through_it():
    layer = LocalLayer((40, 40), 0.25, -5.0, -5.0, inflate_m=0.5, min_hits=2)
    a0, inc, wall = _scan_of_wall(3.0)
    for _ in range(3):
        layer.add_scan((0.0, 0.0, 0.0), a0, inc, wall, 12.0, [])     # a return 3 m ahead, three times
    row, col = int(5.0 / 0.25), int(8.0 / 0.25)
    assert layer.lidar_mask()[row, col]
    v = layer.version
    _, _, far = _scan_of_wall(4.5)                                   # now the beams reach 4.5 m: through it
    passes = 0
    while layer.lidar_mask()[row, col]:
        layer.add_scan((0.0, 0.0, 0.0), a0, inc, far, 12.0, [])
        passes += 1
        assert passes <= 6, "the false return never cleared"
    assert layer.version > v and layer.overlay()[row, col] == 0
    assert layer.lidar_mask()[row, int(9.5 / 0.25)]                   # the wall it sees now is an obstacle


def test_a_robot_farther_off_its_report_than_its_margin_is_still_not_an_obstacle():
    """A follower's scan (margins given) sees the leader 1.5 m from where it reports itself, with a
    margin of 0.4 m: its disc is robot-sized, so it is the group's; a rock's face as far off is kept."""
    from sim_backends.models.lidar import cast_rays

    n = 360
    angles = -math.pi + np.arange(n) * 2 * math.pi / n

    def seen(segments, discs):
        layer = LocalLayer((40, 40), 0.25, -5.0, -5.0, inflate_m=0.5, min_hits=1, robot_clearance_m=1.0)
        r = cast_rays((0.0, 0.0), angles, 12.0, np.asarray(segments, float).reshape(-1, 4),
                      np.asarray(discs, float).reshape(-1, 3))
        layer.add_scan((0.0, 0.0, 0.0), -math.pi, 2 * math.pi / n, r, 12.0, [(3.0, 1.5)], [0.4])
        return layer.lidar_mask()

    leader = seen([], [(3.0, 0.0, 0.3)])                   # truly at (3, 0), reported at (3, 1.5)
    assert not leader.any()
    rock = seen([(2.7, -0.8, 2.7, 0.8)], [])               # a 1.6 m face where the leader truly is
    assert rock[int(5.0 / 0.25), int(7.7 / 0.25)]
    layer = LocalLayer((40, 40), 0.25, -5.0, -5.0, inflate_m=0.5, min_hits=1, robot_clearance_m=1.0)
    r = cast_rays((0.0, 0.0), angles, 12.0, np.empty((0, 4)), np.array([(3.0, 0.0, 0.3)]))
    layer.add_scan((0.0, 0.0, 0.0), -math.pi, 2 * math.pi / n, r, 12.0, [(3.0, 1.5)])   # the leader's own scan
    assert layer.lidar_mask().any()                        # no margins: the plain clearance only
