"""The wire contract: every message that crosses the bus, its codec and its key expressions.

Both sides import this package; it depends only on pydantic and numpy so a robot board
can install it without the station's dependencies.
"""
from agents.wire.codec import WireError, decode, encode
from agents.wire.messages import (
    SCHEMA_VERSION,
    AutomatonInput,
    CameraFix,
    CollisionEvent,
    GpsFix,
    GroupCommand,
    LidarScan,
    Odometry,
    RobotState,
    SimClock,
    SimTruth,
    SlotCommand,
    StationHeartbeat,
    VelocityCommand,
)

LAYER = "contract"

__all__ = [
    "SCHEMA_VERSION", "AutomatonInput", "CameraFix", "CollisionEvent", "GpsFix", "GroupCommand",
    "LidarScan", "Odometry", "RobotState", "SimClock", "SimTruth", "SlotCommand",
    "StationHeartbeat", "VelocityCommand", "WireError", "decode", "encode",
]
