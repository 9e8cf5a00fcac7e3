"""The occupancy grid (S3): world-aligned cells, free / occupied / unknown, inflated by the robot radius.

Cell (row i, column j) covers ``x in [x0 + j*res, x0 + (j+1)*res)`` and
``y in [y0 + i*res, y0 + (i+1)*res)`` (world ENU metres): row 0 is the southern edge.
Values follow ROS's ``nav_msgs/OccupancyGrid``: ``-1`` unknown (never seen), ``0`` free,
``100`` occupied.  Inflation marks every cell within ``inflate_m`` of an obstacle
occupied, so a planner can treat a robot as a point; it does not turn unknown cells free.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

UNKNOWN, FREE, OCCUPIED = -1, 0, 100


@dataclass(frozen=True)
class OccupancyGrid:
    res_m: float
    x0_m: float
    y0_m: float
    cells: np.ndarray          # (rows, cols) int8

    @property
    def shape(self) -> tuple[int, int]:
        return self.cells.shape

    def cell_of(self, x_m: float, y_m: float) -> tuple[int, int]:
        return int(math.floor((y_m - self.y0_m) / self.res_m)), int(math.floor((x_m - self.x0_m) / self.res_m))

    def value_at(self, x_m: float, y_m: float) -> int:
        """The cell's value; outside the grid is unknown."""
        i, j = self.cell_of(x_m, y_m)
        if 0 <= i < self.cells.shape[0] and 0 <= j < self.cells.shape[1]:
            return int(self.cells[i, j])
        return UNKNOWN

    def counts(self) -> dict[str, int]:
        c = self.cells
        return {"unknown": int((c == UNKNOWN).sum()), "free": int((c == FREE).sum()),
                "occupied": int((c == OCCUPIED).sum())}

    def to_image(self) -> np.ndarray:
        """North-up grey image: unknown 128, free 255, occupied 0."""
        img = np.full(self.cells.shape, 128, np.uint8)
        img[self.cells == FREE] = 255
        img[self.cells == OCCUPIED] = 0
        return img[::-1].copy()


def rasterise(shape: tuple[int, int], res_m: float, x0_m: float, y0_m: float,
              polygons_m: list[np.ndarray]) -> np.ndarray:
    """Polygons (world metres) as a uint8 mask over a grid of ``shape`` cells (row 0 south):
    a cell is 1 where its centre is inside a polygon or on its edge (OpenCV fills edge cells)."""
    occ = np.zeros(shape, np.uint8)
    for poly in polygons_m:
        # cell-index coordinates, 16x sub-pixel precision
        px = np.round(((np.asarray(poly, float) - (x0_m, y0_m)) / res_m - 0.5) * 16).astype(np.int32)
        cv2.fillPoly(occ, [px], 1, lineType=cv2.LINE_8, shift=4)
    return occ


def inflation_disk(inflate_m: float, res_m: float) -> np.ndarray:
    """The structuring element that inflates a mask by ``inflate_m``: cells within that distance."""
    r = inflate_m / res_m
    k = int(math.ceil(r))
    yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
    return ((xx * xx + yy * yy) <= r * r + 1e-9).astype(np.uint8)


def clearance_lookup(blocked: np.ndarray, res_m: float, x0_m: float, y0_m: float):
    """A function from world points (n x 2, m) to their distance (m) from the nearest blocked cell
    of ``blocked`` (row 0 at ``y0_m``), by a Euclidean distance transform; 0 outside the grid."""
    dist = cv2.distanceTransform((blocked == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * res_m

    def clearance(points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, float).reshape(-1, 2)
        rows = np.floor((p[:, 1] - y0_m) / res_m).astype(int)
        cols = np.floor((p[:, 0] - x0_m) / res_m).astype(int)
        inside = (rows >= 0) & (rows < dist.shape[0]) & (cols >= 0) & (cols < dist.shape[1])
        out = np.zeros(len(p))
        out[inside] = dist[rows[inside], cols[inside]]
        return out

    return clearance


def build_occupancy(bounds_m: tuple[float, float, float, float], res_m: float, polygons_m: list[np.ndarray],
                    seen: np.ndarray, inflate_m: float) -> OccupancyGrid:
    """Rasterise obstacle polygons (world metres) over ``bounds_m`` (x0, y0, x1, y1).

    ``seen`` is a boolean grid of the same cells (row 0 south) saying which were observed;
    the others stay unknown unless an (inflated) obstacle covers them."""
    x0, y0, x1, y1 = bounds_m
    rows, cols = int(math.ceil((y1 - y0) / res_m)), int(math.ceil((x1 - x0) / res_m))
    if seen.shape != (rows, cols):
        raise ValueError(f"seen has shape {seen.shape}, the grid is {(rows, cols)}")
    occ = rasterise((rows, cols), res_m, x0, y0, polygons_m)
    if inflate_m > 0 and occ.any():
        occ = cv2.dilate(occ, inflation_disk(inflate_m, res_m))
    cells = np.full((rows, cols), UNKNOWN, np.int8)
    cells[seen] = FREE
    cells[occ > 0] = OCCUPIED
    return OccupancyGrid(res_m, x0, y0, cells)
