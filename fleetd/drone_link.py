"""`DroneLink`: the station's link to the accompanying drone (MAVLink).  Seam only for now.

The MAVLink implementation and the simulated drone arrive with the drone issue; the
station holds an optional `DroneLink` and works without one (the group goes on with the
last map when the drone is lost).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


@dataclass(frozen=True)
class DroneTelemetry:
    """Drone state in the local world frame: metres, radians, volts."""

    connected: bool
    armed: bool
    mode: str
    x_m: float
    y_m: float
    alt_m: float
    yaw_rad: float
    battery_v: float


class DroneLink(Protocol):
    def telemetry(self) -> DroneTelemetry | None: ...

    def goto(self, x_m: float, y_m: float, alt_m: float) -> None: ...

    def close(self) -> None: ...
