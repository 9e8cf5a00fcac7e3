"""Perception on drone frames (algorithm layer): what is an obstacle on the ground, where the
robots are (their markers), and the camera's pinhole model and ground homography.

Belongs here: pure functions of images and camera geometry.  Not here: where frames come
from (`fleetd.frames`) or the map they go into (`fleetd.mapping`, `fleetd.station.map_builder`).
"""

LAYER = "algorithm"
