"""`RoverAutopilot`: an ArduPilot Rover-like controller for a simulated ground robot (no I/O).

What a companion computer meets on ArduPilot Rover 4.x, as strictly as it matters:

* boot in MANUAL (``INITIAL_MODE`` 0), disarmed; no GPS fix for ``gps_fix_s``, no EKF origin
  (no position) until ``origin_s``: GUIDED is refused before that ("Mode change failed:
  GUIDED requires position"), and arming is refused with the pre-arm reason ("PreArm: GPS 1:
  Bad fix", "PreArm: AHRS: waiting for home");
* disarmed, the motors do nothing whatever the mode; HOLD stops; MANUAL drives by the pilot's
  sticks (`rc_input`, zero without a transmitter);
* GUIDED takes speed-and-turn-rate targets (from SET_POSITION_TARGET_LOCAL_NED with
  velocity and yaw rate) and stops by itself when none came for ``GUIDED_TIMEOUT_S``
  (Rover's 3 s); targets in any other mode are ignored;
* failsafes: no heartbeat from system SYSID_MYGCS (255) for FS_GCS_TIMEOUT with FS_GCS_ENABLE = 1 -> FS_ACTION (2:
  HOLD by default here); the battery below BATT_LOW_VOLT -> HOLD; each says so in a
  STATUSTEXT; a mode switch on the transmitter (`pilot_mode`) changes the mode under the GCS.

Units: m, s, rad; the body's yaw rate counter-clockwise positive (the MAVLink face turns
NED's clockwise yaw rate around).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

GUIDED_TIMEOUT_S = 3.0
SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_INFO = 2, 4, 6
FORCE_DISARM_MAGIC = 21196


class RoverMode(enum.IntEnum):
    MANUAL = 0
    ACRO = 1
    STEERING = 3
    HOLD = 4
    LOITER = 5
    AUTO = 10
    RTL = 11
    SMART_RTL = 12
    GUIDED = 15
    INITIALISING = 16


NEEDS_POSITION = (RoverMode.GUIDED, RoverMode.LOITER, RoverMode.AUTO, RoverMode.RTL, RoverMode.SMART_RTL)
SUPPORTED = (RoverMode.MANUAL, RoverMode.HOLD, RoverMode.GUIDED)


class RoverDenied(Exception):
    """The vehicle refuses a command now; the message is its STATUSTEXT."""


@dataclass
class RoverParams:
    FS_GCS_ENABLE: int = 0
    FS_GCS_TIMEOUT: float = 5.0
    FS_ACTION: int = 2           # 0 nothing, 1 RTL, 2 HOLD
    BATT_LOW_VOLT: float = 10.5
    ARMING_CHECK: int = 1
    SYSID_MYGCS: int = 255       # the failsafe hears heartbeats only from this system


@dataclass
class RoverEvents:
    texts: list[tuple[int, str]] = field(default_factory=list)


class RoverAutopilot:
    def __init__(self, gps_fix_s: float = 2.0, origin_s: float = 4.0, params: RoverParams | None = None,
                 battery_v: float = 12.4):
        self.gps_fix_s, self.origin_s = gps_fix_s, origin_s
        self.params = params or RoverParams()
        self.mode = RoverMode.MANUAL
        self.armed = False
        self.t = 0.0
        self.battery_v = battery_v
        self._target: tuple[float, float, float] | None = None     # (v, omega, when)
        self._rc = (0.0, 0.0)
        self._gcs_heard: float | None = None
        self.failsafe: str | None = None
        self._events = RoverEvents()

    # -- the estimator --
    @property
    def gps_fix(self) -> bool:
        return self.t >= self.gps_fix_s

    @property
    def has_position(self) -> bool:
        return self.t >= self.origin_s

    # -- commands --
    def set_mode(self, mode: int, by_gcs: bool = True) -> None:
        try:
            m = RoverMode(mode)
        except ValueError:
            raise RoverDenied(f"Mode change failed: unknown mode {mode}") from None
        if m not in SUPPORTED:
            raise RoverDenied(f"Mode change failed: {m.name} not simulated")
        if m in NEEDS_POSITION and not self.has_position:
            raise RoverDenied(f"Mode change failed: {m.name} requires position")
        if m is not self.mode:
            self._text(SEVERITY_INFO, f"Mode {m.name}")
        self.mode = m
        if by_gcs and m is RoverMode.GUIDED:
            self.failsafe = None
        self._target = None

    def arm(self) -> None:
        if self.armed:
            return
        if self.params.ARMING_CHECK:
            if not self.gps_fix:
                raise RoverDenied("PreArm: GPS 1: Bad fix")
            if not self.has_position:
                raise RoverDenied("PreArm: AHRS: waiting for home")
            if self.battery_v < self.params.BATT_LOW_VOLT:
                raise RoverDenied(f"PreArm: Battery 1 below minimum voltage {self.battery_v:.1f}")
        self.armed = True
        self._text(SEVERITY_INFO, "Arming motors")

    def disarm(self, force: bool = False) -> None:
        if self.armed:
            self._text(SEVERITY_INFO, "Disarming motors")
        self.armed = False
        self._target = None

    def velocity_target(self, v_mps: float, omega_radps: float) -> bool:
        """A GUIDED speed and turn rate; False (ignored) in any other mode."""
        if self.mode is not RoverMode.GUIDED:
            return False
        self._target = (v_mps, omega_radps, self.t)
        return True

    def gcs_heartbeat(self) -> None:
        self._gcs_heard = self.t

    # -- the pilot's transmitter and the battery (tests and scenarios) --
    def pilot_mode(self, mode: RoverMode) -> None:
        """The pilot flips the transmitter's mode switch: the mode changes under the GCS."""
        self.set_mode(mode, by_gcs=False)

    def rc_input(self, v_mps: float, omega_radps: float) -> None:
        self._rc = (v_mps, omega_radps)

    # -- stepping --
    def step(self, t: float) -> tuple[float, float, bool]:
        """Advance to ``t``: the (v, omega) the motors drive at, and whether they brake."""
        self.t = t
        p = self.params
        if (p.FS_GCS_ENABLE and self._gcs_heard is not None and self.armed and self.failsafe is None
                and t - self._gcs_heard > p.FS_GCS_TIMEOUT):
            self._failsafe("GCS", p.FS_ACTION)
        if self.armed and self.failsafe is None and self.battery_v < p.BATT_LOW_VOLT:
            self._failsafe("Battery", 2)
        if not self.armed or self.mode is RoverMode.HOLD:
            return 0.0, 0.0, True
        if self.mode is RoverMode.MANUAL:
            return self._rc[0], self._rc[1], self._rc == (0.0, 0.0)
        target = self._target
        if target is None or t - target[2] > GUIDED_TIMEOUT_S:
            return 0.0, 0.0, True
        return target[0], target[1], False

    def _failsafe(self, what: str, action: int) -> None:
        self.failsafe = what
        self._text(SEVERITY_CRITICAL, f"Failsafe: {what}")
        if action in (1, 2):
            self.mode = RoverMode.HOLD
            self._target = None
            self._text(SEVERITY_INFO, "Mode HOLD")

    def _text(self, severity: int, text: str) -> None:
        self._events.texts.append((severity, text))

    def take_events(self) -> RoverEvents:
        out, self._events = self._events, RoverEvents()
        return out
