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
import math
from dataclasses import dataclass, field
from typing import Protocol

LAYER = "adapter"


class LinkState(str, enum.Enum):
    CONNECTING = "connecting"     # never heard the vehicle yet
    CONNECTED = "connected"
    LOST = "lost"                 # no heartbeat within the timeout


class Flight(str, enum.Enum):
    """Where the vehicle is between ground and air (MAV_LANDED_STATE, or inferred)."""

    ON_GROUND = "on_ground"
    TAKING_OFF = "taking_off"
    IN_AIR = "in_air"
    LANDING = "landing"
    UNKNOWN = "unknown"


@dataclass(frozen=True)
class DroneTelemetry:
    """A snapshot of what the vehicle last said (`fleetd.drone.telemetry_book`).

    A value the vehicle has not given, gave too long ago (``stale_after_s``) or gave without
    meaning (a position with no fix or no EKF origin) is NaN / None, and ``unavailable``
    says why, by field group: position, attitude, battery, gps, landed, ekf, home, mission.
    ``ages_s`` is how long ago each group last arrived (station seconds)."""

    link: LinkState
    armed: bool
    mode: str
    x_m: float
    y_m: float
    alt_m: float            # above the local frame's origin altitude
    vx_mps: float
    vy_mps: float
    vz_mps: float
    yaw_rad: float
    battery_v: float
    battery_pct: int
    landed: bool | None
    home: tuple[float, float, float] | None
    mission_seq: int
    stamp_s: float          # station wall time of the last valid position
    reconnects: int
    rel_alt_m: float = math.nan          # above home (GLOBAL_POSITION_INT.relative_alt)
    flight: Flight = Flight.UNKNOWN
    landed_source: str = ""              # "extended_sys_state", "inferred" or "" (unknown)
    gps_fix: int | None = None           # GPS_FIX_TYPE (3 = 3D)
    satellites: int | None = None
    ekf_flags: int | None = None
    prearm_ok: bool | None = None        # SYS_STATUS's pre-arm check bit, where the vehicle reports it
    ages_s: dict = field(default_factory=dict)
    unavailable: dict = field(default_factory=dict)

    @property
    def has_position(self) -> bool:
        return math.isfinite(self.x_m) and math.isfinite(self.y_m)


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


@dataclass(frozen=True)
class StreamStatus:
    """One telemetry message fleetd asked the vehicle for (MAV_CMD_SET_MESSAGE_INTERVAL).

    ``state``: "requested" (asked, not seen yet), "ok", "missing" (asked and accepted, not
    arriving), "refused" (the vehicle said no), "unsupported", "no_answer"."""

    name: str
    requested_hz: float
    state: str
    measured_hz: float | None = None
    age_s: float | None = None


class DroneLink(Protocol):
    def telemetry(self) -> DroneTelemetry | None: ...

    def streams(self) -> list[StreamStatus]: ...

    def vehicle_text(self, since_s: float, prefixes: tuple[str, ...] = ()) -> str: ...

    def arm(self) -> None: ...

    def disarm(self) -> None: ...

    def mission_start(self) -> None: ...

    def set_home(self, x_m: float, y_m: float) -> None: ...

    def takeoff(self, alt_m: float) -> None: ...

    def goto(self, x_m: float, y_m: float, alt_m: float, yaw_rad: float | None = None) -> None: ...

    def land(self) -> None: ...

    def rtl(self) -> None: ...

    def set_mode(self, mode: str) -> None: ...

    def upload_mission(self, waypoints: list[tuple[float, float, float]], takeoff_alt_m: float | None = None,
                       end: str = "rtl") -> None: ...

    def close(self) -> None: ...
