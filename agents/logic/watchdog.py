"""The agent's safety rule: when must the robot be held at zero velocity, and why.

Pure: the agent passes in what it last heard and when (on its own clock).  E-stop wins
over everything; then a lost station, an expired or missing command, stale sensors.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class HaltReason(str, Enum):
    """Why the robot is held at zero velocity (on the wire: `agents.wire.messages.HaltReason`,
    with the same values)."""

    NONE = "none"
    NO_COMMAND = "no_command"          # no valid command, or the last one expired
    STATION_LOST = "station_lost"      # no station heartbeat within the timeout
    ESTOP = "estop"                    # a group e-stop is latched
    DRIVER_FAULT = "driver_fault"      # the driver reports no fresh sensor data


@dataclass(frozen=True, slots=True)
class LinkTimes:
    """Receive times (agent clock, s) of the last valid messages; None if never received."""

    heartbeat_at: float | None
    command_at: float | None
    command_deadline: float | None
    odometry_at: float | None


def halt_reason(now: float, link: LinkTimes, estop: bool, timeout_s: float, sensor_timeout_s: float) -> HaltReason:
    if estop:
        return HaltReason.ESTOP
    if link.heartbeat_at is None or now - link.heartbeat_at > timeout_s:
        return HaltReason.STATION_LOST
    if (link.command_at is None or link.command_deadline is None
            or now > link.command_deadline or now - link.command_at > timeout_s):
        return HaltReason.NO_COMMAND
    if link.odometry_at is None or now - link.odometry_at > sensor_timeout_s:
        return HaltReason.DRIVER_FAULT
    return HaltReason.NONE
