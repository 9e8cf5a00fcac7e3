"""The agent's safety rule: when must the robot be held at zero velocity, and why.

Pure: the agent passes in what it last heard and when (on its own clock).  E-stop wins
over everything; then a lost station, a hold awaiting the operator's release after a long
loss, an expired or missing command, stale sensors.

How long the station may stay silent depends on the speed: the robot must be at rest within
``standstill_s`` of the station's last heartbeat, so the time to brake at the drive's braking
limits (and two loop periods: the tick that notices, the driver's) comes off that budget
(`link_timeout_s`).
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
    AWAIT_RELEASE = "await_release"    # the station was lost for longer than the latch time


@dataclass(frozen=True, slots=True)
class LinkTimes:
    """Receive times (agent clock, s) of the last valid messages; None if never received."""

    heartbeat_at: float | None
    command_at: float | None
    command_deadline: float | None
    odometry_at: float | None


def stop_time_s(v_mps: float, omega_radps: float, brake_mps2: float, brake_alpha_radps2: float) -> float:
    """Seconds to come to rest from (v, omega) braking at (``brake_mps2``, ``brake_alpha_radps2``)."""
    return max(abs(v_mps) / brake_mps2, abs(omega_radps) / brake_alpha_radps2)


def link_timeout_s(standstill_s: float, stop_s: float, loop_period_s: float, timeout_s: float) -> float:
    """How long (s) the station may stay silent before the robot is halted: the standstill
    budget less the time to stop and two loop periods, never more than ``timeout_s``."""
    return min(timeout_s, standstill_s - stop_s - 2.0 * loop_period_s)


def halt_reason(now: float, link: LinkTimes, estop: bool, timeout_s: float, sensor_timeout_s: float,
                awaiting_release: bool = False, station_timeout_s: float | None = None) -> HaltReason:
    """Why the robot must be held now (`HaltReason.NONE`: it may move).  ``station_timeout_s``
    (default ``timeout_s``) is how long the heartbeat may be missing; ``timeout_s`` how old
    the last command may be."""
    if estop:
        return HaltReason.ESTOP
    silent = timeout_s if station_timeout_s is None else station_timeout_s
    if link.heartbeat_at is None or now - link.heartbeat_at > silent:
        return HaltReason.STATION_LOST
    if awaiting_release:
        return HaltReason.AWAIT_RELEASE
    if (link.command_at is None or link.command_deadline is None
            or now > link.command_deadline or now - link.command_at > timeout_s):
        return HaltReason.NO_COMMAND
    if link.odometry_at is None or now - link.odometry_at > sensor_timeout_s:
        return HaltReason.DRIVER_FAULT
    return HaltReason.NONE
