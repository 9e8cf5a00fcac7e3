"""Planar and geodetic geometry (algorithm layer): poses in the fleet's local ENU frame
(`pose`) and WGS84 <-> local ENU conversion (`geodesy`).

Belongs here: pure value objects and functions of positions and angles.  Not here: anything
that reads a sensor or a clock, or knows a message type.
"""
from agents.geometry.pose import Pose, wrap_angle

LAYER = "algorithm"

__all__ = ["Pose", "wrap_angle"]
