"""Write planar trajectories as TUM files and occupancy grids as ROS map_server maps.

- TUM: one line per pose, ``timestamp tx ty tz qx qy qz qw`` (s, m; the yaw as a unit
  quaternion about z), the format `evo` and most SLAM tools read.
- map_server: ``map.png`` (0 occupied, 254 free, 205 unknown; north up) and ``map.yaml``
  (``image``, ``resolution`` in m per pixel, ``origin`` = the pose of the lower-left pixel,
  ``negate``, ``occupied_thresh``, ``free_thresh``), as ROS's map_saver writes them.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def write_tum(path: str | Path, poses, stamps) -> None:
    with open(path, "w") as f:
        for (x, y, yaw), t in zip(poses, stamps):
            f.write(f"{t:.6f} {x:.6f} {y:.6f} 0 0 0 {math.sin(yaw / 2):.9f} {math.cos(yaw / 2):.9f}\n")


def map_image(occupied: np.ndarray, free: np.ndarray) -> np.ndarray:
    """The map_server picture (row 0 north) of a grid whose row 0 is its south edge."""
    img = np.full(occupied.shape, 205, np.uint8)
    img[free] = 254
    img[occupied] = 0
    return img[::-1]


def write_map_server(directory: str | Path, occupied: np.ndarray, free: np.ndarray, res_m: float,
                     x0_m: float, y0_m: float, name: str = "map") -> tuple[Path, Path]:
    """Write ``name.png`` and ``name.yaml`` into ``directory``; returns their paths."""
    import cv2

    directory = Path(directory)
    png, yaml = directory / f"{name}.png", directory / f"{name}.yaml"
    if not cv2.imwrite(str(png), map_image(occupied, free)):
        raise OSError(f"{png}: could not write the map image")
    yaml.write_text(f"image: {png.name}\nresolution: {res_m:g}\norigin: [{x0_m:.4f}, {y0_m:.4f}, 0.0]\n"
                    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return png, yaml
