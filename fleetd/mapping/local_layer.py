"""What the mission learns about obstacles, as a layer over the planning grid (S7): the leader's
lidar and the drone's map, on top of the configured world map.

The lidar part is S4's log-odds occupancy grid (`fleetd.slam.log_odds`) on the planning
grid's cells: each scan, put in the world through the leader's pose (the SLAM's, when it
runs), raises the cells of its returns and lowers every cell its beams crossed.  A cell is an
obstacle once about ``min_hits`` returns fell in it (one stray return is noise), and stops
being one when the lidar has seen through it a few times: a false return, or an obstacle that
moved, no longer blocks the route for good.  Returns within ``robot_clearance_m`` of a
robot's reported position are the group itself: their beams clear the cells up to the robot
but mark nothing.  In the followers' scans (those given per-robot margins), a robot-sized run of
returns (at most ``ROBOT_SIZE_M`` end to end) within ``ROBOT_SEARCH_EXTRA_M`` more is the group
too: a leader on a poor GPS was 1.1 m from its report at a 1-sigma of 0.2 m, the followers' scans
wrote it into the map on its own goal, and the group waited there for good (`rock_field`).
The drone's map (S3) comes as obstacle polygons in world metres, each time fleetd re-derives
it; they replace the previous set (`set_drone_obstacles`).  `overlay` is the union of both,
inflated like the configured map's, for the planner; ``version`` grows whenever the blocked
cells change, so the station knows when to look at its route again.
"""
from __future__ import annotations


import math

import cv2
import numpy as np

from fleetd.mapping.occupancy import inflation_disk, rasterise
from fleetd.slam.log_odds import LogOddsGrid, LogOddsParams, returns_near, robot_sized_near


ROBOT_SIZE_M = 0.8             # a robot (0.6 m across) seen end to end, with a little spare
ROBOT_SEARCH_EXTRA_M = 1.0     # how much farther from its report than the margins it may be


def layer_params(min_hits: int) -> LogOddsParams:
    """Log-odds steps for which ``min_hits`` returns (and not one fewer) make a fresh cell an
    obstacle, and about three passes of the lidar through a just-marked cell clear it."""
    l_occ = math.log(0.7 / 0.3)
    threshold = (min_hits - 0.5) * l_occ
    occupied_above = 1.0 / (1.0 + math.exp(-threshold))
    p_max = 1.0 / (1.0 + math.exp(-(threshold + 2.5 * l_occ)))
    return LogOddsParams(p_occupied=0.7, p_free=0.4, p_min=0.12, p_max=max(p_max, occupied_above + 0.01),
                         occupied_above=occupied_above, free_below=0.35)


class LocalLayer:
    def __init__(self, shape: tuple[int, int], res_m: float, x0_m: float, y0_m: float, inflate_m: float,
                 min_hits: int = 2, robot_clearance_m: float = 0.6):
        self.shape, self.res_m, self.x0_m, self.y0_m = shape, res_m, x0_m, y0_m
        self.inflate_m, self.min_hits, self.robot_clearance_m = inflate_m, min_hits, robot_clearance_m
        self.lidar = LogOddsGrid(shape, res_m, x0_m, y0_m, layer_params(min_hits))
        self._lidar_mask = np.zeros(shape, bool)
        self.drone = np.zeros(shape, np.uint8)   # the drone map's obstacle cells, not inflated
        self.version = 0
        self._overlay: np.ndarray | None = None
        self._disk = inflation_disk(inflate_m, res_m)
        self._clearance: dict[float, np.ndarray] = {}
        self._clearance_key: tuple | None = None

    def add_scan(self, pose: tuple[float, float, float], angle_min: float, increment: float, ranges: np.ndarray,
                 range_max: float, robots_xy: list[tuple[float, float]],
                 robots_margin_m: list[float] | None = None) -> int:
        """Integrate a scan; ``pose`` is the scanning robot's (x, y, yaw).  Returns within
        ``robot_clearance_m`` (plus each robot's ``robots_margin_m``: how unsure its position is) of
        ``robots_xy`` are the group.  Returns the cells that became obstacles (cells that cleared
        count in ``version`` too)."""
        r = np.asarray(ranges, float)
        angles = angle_min + np.arange(len(r)) * increment
        radius = self.robot_clearance_m if robots_margin_m is None else \
            [self.robot_clearance_m + m for m in robots_margin_m]
        group = returns_near(pose, angles, r, robots_xy, radius)
        if robots_margin_m is not None:
            # a robot farther off its report than its 1-sigma says (a drifting leader) is still
            # the group's: a robot-sized run of returns within a metre more is skipped too
            group |= robot_sized_near(pose, angles, r, robots_xy, self.robot_clearance_m + ROBOT_SEARCH_EXTRA_M
                                      + max(robots_margin_m, default=0.0), ROBOT_SIZE_M)
        if not self.lidar.integrate(pose, angles, r, range_max * 0.999, group):
            return 0
        mask = self.lidar.occupied()
        new = int(np.count_nonzero(mask & ~self._lidar_mask))
        if not np.array_equal(mask, self._lidar_mask):
            self._lidar_mask = mask
            self.version += 1
            self._overlay = None
        return new

    def set_drone_obstacles(self, polygons_m: list[np.ndarray]) -> int:
        """The drone map's obstacles (world metres), replacing the previous ones; returns the cells
        that became obstacles."""
        cells = rasterise(self.shape, self.res_m, self.x0_m, self.y0_m, polygons_m)
        if np.array_equal(cells, self.drone):
            return 0
        new = int(np.count_nonzero(cells & ~self.drone))
        self.drone = cells
        self.version += 1
        self._overlay = None
        return new

    def lidar_mask(self) -> np.ndarray:
        """The cells the lidar marks as obstacles now (bool, not inflated)."""
        return self._lidar_mask

    def restore_lidar(self, log_odds: np.ndarray) -> bool:
        """Take the lidar grid's log-odds back (a restarted station); False if it is not this grid's."""
        log_odds = np.asarray(log_odds, np.float32)
        if log_odds.shape != self.lidar.l.shape:
            return False
        self.lidar.l = log_odds.copy()
        self._lidar_mask = self.lidar.occupied()
        self.version += 1
        self._overlay = None
        return True

    def sources_near(self, row: int, col: int) -> list[str]:
        """Which sources block cell (row, col) once inflated: "the drone map", "the lidar"."""
        k = self._disk.shape[0] // 2
        win = np.s_[max(0, row - k):row + k + 1, max(0, col - k):col + k + 1]
        return [name for name, mask in (("the drone map", self.drone), ("the lidar", self.lidar_mask()))
                if mask[win].any()]

    @property
    def obstacle_cells(self) -> int:
        """Cells the lidar marked as obstacles."""
        return int(np.count_nonzero(self.lidar_mask()))

    @property
    def drone_cells(self) -> int:
        """Cells the drone map marked as obstacles."""
        return int(np.count_nonzero(self.drone))

    def overlay(self) -> np.ndarray:
        """Obstacle cells of both sources inflated by ``inflate_m`` (uint8, 1 = blocked)."""
        if self._overlay is None:
            occ = self.lidar_mask().astype(np.uint8) | self.drone
            self._overlay = cv2.dilate(occ, self._disk) if occ.any() else occ
        return self._overlay

    def clearance(self, base: np.ndarray, clearance_m: float) -> np.ndarray:
        """Cells within ``clearance_m`` of an obstacle of ``base`` (the world map's cells, not inflated),
        the drone map or the lidar (bool): where a robot's centre may not be.  Cached per version."""
        key = (self.version, id(base))
        if self._clearance_key != key:
            self._clearance, self._clearance_key = {}, key
        if clearance_m not in self._clearance:
            occ = base.astype(np.uint8) | self.lidar_mask().astype(np.uint8) | self.drone
            disk = inflation_disk(clearance_m, self.res_m)
            self._clearance[clearance_m] = (cv2.dilate(occ, disk) if occ.any() else occ) > 0
        return self._clearance[clearance_m]

    def core(self) -> np.ndarray:
        """The overlay one cell thinner: for asking whether a route is blocked, so that a route that
        hugs a known obstacle's inflation is not taken as blocked when the lidar sees that obstacle
        (its returns rasterise a cell differently from the map's polygon)."""
        over = self.overlay()
        return cv2.erode(over, np.ones((3, 3), np.uint8)) if over.any() else over
