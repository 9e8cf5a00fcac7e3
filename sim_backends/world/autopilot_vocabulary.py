"""The simulated autopilot's vocabulary: ArduCopter's modes, its refusals, mission items, step events, constants.

Shared by `sim_backends.world.autopilot` (which re-exports them) and its MAVLink face.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

FORCE_DISARM_MAGIC = 21196
SPOOL_S = 1.0           # motor spool-up before a take-off climbs, s (MOT_SPOOL_TIME plus the run-up)
SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_INFO = 2, 4, 6
PREARM_FIRST_S, PREARM_PERIOD_S = 15.0, 30.0


class Mode(enum.IntEnum):
    STABILIZE = 0
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    LAND = 9


ARMABLE = (Mode.STABILIZE, Mode.GUIDED, Mode.LOITER)
NEEDS_POSITION = (Mode.GUIDED, Mode.AUTO, Mode.LOITER, Mode.RTL)


class CommandDenied(Exception):
    """The vehicle refuses a command in its current state; the message says why, as its STATUSTEXT."""

    def __init__(self, text: str, severity: int = SEVERITY_WARNING):
        super().__init__(text)
        self.severity = severity


class ItemKind(enum.Enum):
    WAYPOINT = "waypoint"
    TAKEOFF = "takeoff"
    LAND = "land"
    RTL = "rtl"
    CHANGE_SPEED = "change_speed"


@dataclass(frozen=True)
class MissionItem:
    """A mission step in the local frame; x, y are NaN for "wherever the vehicle is then"."""

    kind: ItemKind
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    speed: float = 0.0


@dataclass
class Events:
    """What happened during a step, for the MAVLink face to report."""

    texts: list[tuple[int, str]] = field(default_factory=list)     # (severity, text)
    reached: list[int] = field(default_factory=list)               # mission item indices
    home_changed: bool = False
