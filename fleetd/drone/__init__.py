"""The station's link to the accompanying drone (adapter layer).

`DroneLink` is the interface the station uses; `fleetd.drone.mavlink_link.MavlinkDroneLink`
implements it over MAVLink 2 (pymavlink) for ArduPilot vehicles and the simulated drone.
The station works without a drone: the group goes on with the last map when it is lost.
Belongs here: the protocol and its conversions.  Not here: where the drone should fly
(`fleetd.drone_guidance`) or the thread that flies it (`fleetd.runtime.drone_supervisor`).

Every position here is in the fleet's local ENU frame (metres; ``alt_m`` is height above
the frame's origin altitude); yaw is ENU (counter-clockwise from east).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

LAYER = "adapter"


class LinkState(str, enum.Enum):
    CONNECTING = "connecting"     # never heard the vehicle yet
    CONNECTED = "connected"
    LOST = "lost"                 # no heartbeat within the timeout


@dataclass(frozen=True)
class DroneTelemetry:
    link: LinkState
    armed: bool
    mode: str
    x_m: float
    y_m: float
    alt_m: float
    vx_mps: float
    vy_mps: float
    vz_mps: float
    yaw_rad: float
    battery_v: float
    battery_pct: int
    landed: bool
    home: tuple[float, float, float] | None
    mission_seq: int
    stamp_s: float          # station wall time of the last position update
    reconnects: int


class DroneLinkError(Exception):
    """Base of the drone link's typed errors."""


class LinkDown(DroneLinkError):
    """The vehicle is not connected (no heartbeat within the timeout)."""


class CommandDenied(DroneLinkError):
    """The vehicle answered DENIED / FAILED / UNSUPPORTED; ``reason`` is its STATUSTEXT, if any."""

    def __init__(self, command: str, result: str, reason: str = ""):
        super().__init__(f"{command} refused by the vehicle: {result}" + (f" ({reason})" if reason else ""))
        self.command = command
        self.result = result
        self.reason = reason


class CommandTimeout(DroneLinkError):
    """No COMMAND_ACK within the timeout, retries included."""


class DroneLink(Protocol):
    def telemetry(self) -> DroneTelemetry | None: ...

    def arm(self) -> None: ...

    def takeoff(self, alt_m: float) -> None: ...

    def goto(self, x_m: float, y_m: float, alt_m: float, yaw_rad: float | None = None) -> None: ...

    def land(self) -> None: ...

    def rtl(self) -> None: ...

    def set_mode(self, mode: str) -> None: ...

    def upload_mission(self, waypoints: list[tuple[float, float, float]], takeoff_alt_m: float | None = None,
                       end: str = "rtl") -> None: ...

    def close(self) -> None: ...
