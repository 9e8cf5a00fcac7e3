"""The wire contract (contract layer): every message that crosses the bus, its codec and its key
expressions.

Both sides import this package; it depends only on pydantic and numpy so a robot board
can install it without the station's dependencies.  Belongs here: message models, their
byte encodings, the key table.  Not here: sessions and subscriptions (`agents.transport`),
counting what was dropped (`agents.transport.drops`), what anyone does with a message.
"""
from agents.wire.agent_info import AgentInfo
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
    RejoinRequest,
    RobotState,
    SensorBatch,
    SimClock,
    SimTruth,
    SlotCommand,
    StationHeartbeat,
    VelocityCommand,
)

LAYER = "contract"

__all__ = [
    "SCHEMA_VERSION", "AgentInfo", "AutomatonInput", "CameraFix", "CollisionEvent", "GpsFix", "GroupCommand",
    "LidarScan", "Odometry", "RejoinRequest", "RobotState", "SensorBatch", "SimClock", "SimTruth", "SlotCommand",
    "StationHeartbeat", "VelocityCommand", "WireError", "decode", "encode",
]
