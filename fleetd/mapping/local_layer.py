"""What the mission learns about obstacles, as a layer over the planning grid (S7): the leader's
lidar and the drone's map, on top of the configured world map.

Each scan's returns (finite ranges short of the maximum) are put in the world frame through
the leader's pose and counted per cell of the planning grid; a cell is an obstacle once
``min_hits`` returns fell in it (one stray return is noise).  Returns within
``robot_clearance_m`` of a robot's reported position are the group itself and are skipped.
The drone's map (S3) comes as obstacle polygons in world metres, each time fleetd re-derives
it; they replace the previous set (`set_drone_obstacles`).  `overlay` is the union of both,
inflated like the configured map's, for the planner; ``version`` grows whenever the blocked
cells change, so the station knows when to look at its route again.
"""
from __future__ import annotations


import cv2
import numpy as np

from fleetd.mapping.occupancy import inflation_disk, rasterise


class LocalLayer:
    def __init__(self, shape: tuple[int, int], res_m: float, x0_m: float, y0_m: float, inflate_m: float,
                 min_hits: int = 2, robot_clearance_m: float = 0.6):
        self.shape, self.res_m, self.x0_m, self.y0_m = shape, res_m, x0_m, y0_m
        self.inflate_m, self.min_hits, self.robot_clearance_m = inflate_m, min_hits, robot_clearance_m
        self.hits = np.zeros(shape, np.uint16)
        self.drone = np.zeros(shape, np.uint8)   # the drone map's obstacle cells, not inflated
        self.version = 0
        self._overlay: np.ndarray | None = None
        self._disk = inflation_disk(inflate_m, res_m)

    def add_scan(self, pose: tuple[float, float, float], angle_min: float, increment: float, ranges: np.ndarray,
                 range_max: float, robots_xy: list[tuple[float, float]]) -> int:
        """Count a scan's returns; ``pose`` is the scanning robot's (x, y, yaw).  Returns the cells that
        became obstacles."""
        r = np.asarray(ranges, float)
        k = np.nonzero(np.isfinite(r) & (r < range_max * 0.999))[0]
        if len(k) == 0:
            return 0
        a = pose[2] + angle_min + k * increment
        px, py = pose[0] + r[k] * np.cos(a), pose[1] + r[k] * np.sin(a)
        keep = np.ones(len(k), bool)
        for x, y in robots_xy:
            keep &= np.hypot(px - x, py - y) > self.robot_clearance_m
        rows = np.floor((py[keep] - self.y0_m) / self.res_m).astype(int)
        cols = np.floor((px[keep] - self.x0_m) / self.res_m).astype(int)
        inside = (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])
        rows, cols = rows[inside], cols[inside]
        before = self.hits >= self.min_hits
        np.add.at(self.hits, (rows, cols), 1)
        new = int(np.count_nonzero((self.hits >= self.min_hits) & ~before))
        if new:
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
        """The cells the lidar marked as obstacles (bool, not inflated)."""
        return self.hits >= self.min_hits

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

    def core(self) -> np.ndarray:
        """The overlay one cell thinner: for asking whether a route is blocked, so that a route that
        hugs a known obstacle's inflation is not taken as blocked when the lidar sees that obstacle
        (its returns rasterise a cell differently from the map's polygon)."""
        over = self.overlay()
        return cv2.erode(over, np.ones((3, 3), np.uint8)) if over.any() else over
