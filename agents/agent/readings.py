"""`SensorReadings`: what the robot's sensors produced since the agent's last tick (its input).

A `RobotDriver` (`agents.drivers.driver`) returns one from each ``read``; the agent
component steps on it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from agents.wire.messages import GpsFix, LidarScan, Odometry


@dataclass
class SensorReadings:
    """Everything the sensors produced since the previous `RobotDriver.read`, oldest first.

    ``fault``: the driver's fault now, in words for the operator (None: the devices work);
    while set the agent holds the robot.  ``battery_v`` / ``battery_pct``: the main battery's
    latest reading, where the drive measures it."""

    odometry: list[Odometry] = field(default_factory=list)
    gps: list[GpsFix] = field(default_factory=list)
    scan: LidarScan | None = None
    fault: str | None = None
    battery_v: float | None = None
    battery_pct: float | None = None
