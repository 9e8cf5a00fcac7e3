"""`Autopilot`: an ArduCopter-like flight controller for the simulated drone (a component: no I/O).

Modes follow ArduCopter's numbering and rules: the vehicle boots in STABILIZE, disarmed
and landed; it arms only on the ground in STABILIZE / GUIDED / LOITER; takes off only in
GUIDED and armed; GUIDED flies to position targets; AUTO flies the uploaded mission;
LOITER holds; RTL climbs to RTL_ALT, flies home and lands; LAND descends and disarms.
Without an RC link STABILIZE holds position (ALT_HOLD-like), a simplification.
Failsafes: no GCS heartbeat for FS_GCS_TIMEOUT while flying -> FS_GCS_ENABLE's action;
remaining capacity below BATT_LOW_MAH -> BATT_FS_LOW_ACT's action.

Positions are in the local ENU frame; ``z`` is height above home (the ground).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from sim_backends.models.battery import BatteryState, drain
from sim_backends.models.drone_dynamics import DroneLimits, DroneState, step, velocity_towards
from sim_backends.models.autopilot_params import ParamSet
from sim_backends.config.scenario import DroneSpec

FORCE_DISARM_MAGIC = 21196


class Mode(enum.IntEnum):
    STABILIZE = 0
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    LAND = 9


ARMABLE = (Mode.STABILIZE, Mode.GUIDED, Mode.LOITER)


class CommandDenied(Exception):
    """The vehicle refuses a command in its current state; the message says why."""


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


class Autopilot:
    def __init__(self, spec: DroneSpec):
        self.spec = spec
        lim = spec.limits
        self.limits = DroneLimits(lim.speed_mps, lim.accel_mps2, lim.climb_mps, lim.descent_mps, lim.yaw_rate_radps)
        hx, hy = spec.home_m
        self.home = (hx, hy, 0.0)
        self.state = DroneState(hx, hy, 0.0, yaw=spec.yaw_rad)
        b = spec.battery
        self.battery = BatteryState(b.capacity_mah, b.capacity_mah * (1.0 - b.initial_charge), b.cells)
        self.params = ParamSet()
        self.mode = Mode.STABILIZE
        self.armed = False
        self.target: tuple[float, float, float] | None = None
        self.target_yaw: float | None = None
        self.speed_override: float | None = None
        self.mission: list[MissionItem] = []
        self.mission_index = 0
        self._rtl_phase = "climb"
        self._landed_since: float | None = None
        self._gcs_seen_at: float | None = None
        self.gcs_failsafe = False
        self.battery_failsafe = False
        self._pending = Events()

    # ------------------------------------------------------------------ commands
    @property
    def landing(self) -> bool:
        """Descending to land: LAND, or the last leg of RTL."""
        return self.mode is Mode.LAND or (self.mode is Mode.RTL and self._rtl_phase == "land")

    @property
    def flying(self) -> bool:
        return self.armed and not self.state.on_ground

    def arm(self, now: float) -> None:
        if self.armed:
            return
        if self.mode not in ARMABLE:
            raise CommandDenied(f"Arm: mode {self.mode.name} not armable")
        if not self.state.on_ground:
            raise CommandDenied("Arm: vehicle is not landed")
        if self._battery_low():
            raise CommandDenied("Arm: battery below BATT_LOW_MAH")
        self.armed = True
        self._landed_since = now
        self._text(6, "Arming motors")

    def disarm(self, force: bool = False) -> None:
        if self.armed and not self.state.on_ground and not force:
            raise CommandDenied("Disarm: vehicle is flying (use force)")
        self.armed = False
        self.target = None
        self._text(6, "Disarming motors")

    def set_mode(self, mode: int) -> None:
        try:
            m = Mode(mode)
        except ValueError:
            raise CommandDenied(f"Mode change to {mode} failed: unknown mode "
                                f"(known: {', '.join(f'{x.value} {x.name}' for x in Mode)})") from None
        if m is Mode.AUTO and not any(i.kind is not ItemKind.CHANGE_SPEED for i in self.mission):
            raise CommandDenied("Mode change to AUTO failed: no mission")
        if m is self.mode:
            return   # as ArduCopter: asking for the mode it is in changes nothing (a takeoff under way goes on)
        self._enter(m)

    def _enter(self, m: Mode) -> None:
        s = self.state
        if m is Mode.LOITER or m is Mode.STABILIZE:
            self.target = (s.x, s.y, s.z)
        elif m is Mode.GUIDED:
            self.target = (s.x, s.y, s.z) if self.flying else None
        elif m is Mode.RTL:
            self._rtl_phase = "climb"
        elif m is Mode.AUTO:
            self.mission_index = min(self.mission_index, len(self.mission) - 1) if self.mission else 0
        self.mode = m
        self._text(6, f"Mode {m.name}")

    def takeoff(self, alt_m: float) -> None:
        if not (0.5 <= alt_m <= 500.0):
            raise CommandDenied(f"Takeoff: altitude {alt_m:g} m out of range 0.5..500")
        if self.mode is not Mode.GUIDED:
            raise CommandDenied(f"Takeoff: mode {self.mode.name}, takeoff needs GUIDED")
        if not self.armed:
            raise CommandDenied("Takeoff: vehicle not armed")
        if not self.state.on_ground:
            raise CommandDenied("Takeoff: already flying")
        s = self.state
        self.target = (s.x, s.y, alt_m)

    def goto(self, x: float, y: float, z: float, yaw: float | None = None) -> None:
        """A GUIDED position target (SET_POSITION_TARGET_*, DO_REPOSITION)."""
        if not self.flying:
            raise CommandDenied("Guided target refused: vehicle not flying")
        if not (0.5 <= z <= 500.0):
            raise CommandDenied(f"Guided target refused: altitude {z:g} m out of range 0.5..500")
        if self.mode is not Mode.GUIDED:
            self._enter(Mode.GUIDED)
        self.target = (x, y, z)
        self.target_yaw = yaw

    def change_speed(self, speed_mps: float) -> None:
        if not (0.2 <= speed_mps <= self.limits.speed):
            raise CommandDenied(f"Change speed: {speed_mps:g} m/s out of range 0.2..{self.limits.speed:g}")
        self.speed_override = speed_mps

    def land(self) -> None:
        self._enter(Mode.LAND)

    def rtl(self) -> None:
        if not self.flying:
            raise CommandDenied("RTL: vehicle not flying")
        self._enter(Mode.RTL)

    def set_mission(self, items: list[MissionItem]) -> None:
        if self.mode is Mode.AUTO and self.flying:
            raise CommandDenied("Mission upload refused while flying it in AUTO")
        self.mission = list(items)
        self.mission_index = 0

    def gcs_heartbeat(self, now: float) -> None:
        self._gcs_seen_at = now
        if self.gcs_failsafe:
            self.gcs_failsafe = False
            self._text(6, "GCS Failsafe Cleared")

    # ------------------------------------------------------------------ the loop
    def step(self, now: float, dt: float) -> Events:
        self._check_failsafes(now)
        v_cmd, yaw_cmd = self._guidance(now)
        if not self.armed:
            v_cmd = (0.0, 0.0, min(0.0, v_cmd[2]) if not self.state.on_ground else 0.0)
        self.state = step(self.state, v_cmd, yaw_cmd, self.limits, dt)
        current = self._current()
        self.battery = drain(self.battery, current, dt)
        self._auto_disarm(now)
        out, self._pending = self._pending, Events()
        return out

    def _speed(self) -> float:
        return min(self.speed_override or self.params.get("WPNAV_SPEED") / 100.0, self.limits.speed)

    def _fly_to(self, tx: float, ty: float, tz: float) -> tuple[float, float, float]:
        return velocity_towards(self.state, tx, ty, tz, self.limits, self._speed())

    def _guidance(self, now: float) -> tuple[tuple[float, float, float], float | None]:
        s = self.state
        if not self.armed:
            return (0.0, 0.0, 0.0), None
        m = self.mode
        if m is Mode.LAND:
            return self._land_velocity(), None
        if m is Mode.RTL:
            return self._rtl_velocity(), None
        if m is Mode.AUTO:
            return self._auto_velocity(), None
        if self.target is None:   # GUIDED on the ground before takeoff, or nothing to do
            return (0.0, 0.0, 0.0), None
        tx, ty, tz = self.target
        yaw = self.target_yaw
        if yaw is None and math.hypot(tx - s.x, ty - s.y) > 2.0:
            yaw = math.atan2(ty - s.y, tx - s.x)
        return self._fly_to(tx, ty, tz), yaw

    def _land_velocity(self) -> tuple[float, float, float]:
        s = self.state
        descent = self.params.get("LAND_SPEED") / 100.0 if s.z < 10.0 else self.limits.descent
        return (0.0 - s.vx * 0.5, 0.0 - s.vy * 0.5, -descent)

    def _rtl_velocity(self) -> tuple[float, float, float]:
        s = self.state
        hx, hy, _ = self.home
        alt = max(self.params.get("RTL_ALT") / 100.0, 0.0)
        if self._rtl_phase == "climb":
            if s.z >= min(alt, 500.0) - 0.3 or math.hypot(hx - s.x, hy - s.y) < 1.0:
                self._rtl_phase = "return"
            else:
                return (0.0, 0.0, self.limits.climb)
        if self._rtl_phase == "return":
            if math.hypot(hx - s.x, hy - s.y) < 0.5 and math.hypot(s.vx, s.vy) < 0.3:
                self._rtl_phase = "land"
            else:
                return self._fly_to(hx, hy, max(s.z, alt))
        return self._land_velocity()

    def _auto_velocity(self) -> tuple[float, float, float]:
        s = self.state
        while self.mission_index < len(self.mission):
            item = self.mission[self.mission_index]
            if item.kind is ItemKind.CHANGE_SPEED:
                self.speed_override = item.speed
                self._reach()
                continue
            if item.kind is ItemKind.TAKEOFF:
                if s.z >= item.z - 0.3:
                    self._reach()
                    continue
                return (0.0, 0.0, self.limits.climb)
            if item.kind is ItemKind.WAYPOINT:
                if math.dist((s.x, s.y, s.z), (item.x, item.y, item.z)) < 1.0:
                    self._reach()
                    continue
                return self._fly_to(item.x, item.y, item.z)
            if item.kind is ItemKind.RTL:
                self._reach()
                self._enter(Mode.RTL)
                return self._rtl_velocity()
            if item.kind is ItemKind.LAND:
                if not math.isnan(item.x) and math.hypot(item.x - s.x, item.y - s.y) > 0.5:
                    return self._fly_to(item.x, item.y, s.z)
                if s.on_ground:   # like ArduCopter: a mission that lands disarms
                    self._reach()
                    self.disarm()
                    return (0.0, 0.0, 0.0)
                return self._land_velocity()
        hold = self.mission[-1] if self.mission else None
        if hold is not None and hold.kind is ItemKind.WAYPOINT:
            return self._fly_to(hold.x, hold.y, hold.z)
        return (0.0, 0.0, 0.0)

    def _reach(self) -> None:
        self._pending.reached.append(self.mission_index)
        self.mission_index += 1

    def _check_failsafes(self, now: float) -> None:
        if not self.flying:
            return
        action = int(self.params.get("FS_GCS_ENABLE"))
        timeout = self.params.get("FS_GCS_TIMEOUT")
        if (action and not self.gcs_failsafe and self._gcs_seen_at is not None
                and now - self._gcs_seen_at > timeout):
            self.gcs_failsafe = True
            self._text(2, "GCS Failsafe")
            self._failsafe_action({1: Mode.RTL, 5: Mode.LAND, 100: Mode.LOITER}.get(action, Mode.RTL))
        if not self.battery_failsafe and self._battery_low():
            self.battery_failsafe = True
            self._text(2, "Battery Failsafe")
            act = int(self.params.get("BATT_FS_LOW_ACT"))
            if act:
                self._failsafe_action(Mode.LAND if act == 1 else Mode.RTL)

    def _failsafe_action(self, mode: Mode) -> None:
        if self.mode in (Mode.LAND,) or (self.mode is Mode.RTL and mode is not Mode.LAND):
            return
        self._enter(mode)

    def _battery_low(self) -> bool:
        low = self.params.get("BATT_LOW_MAH")
        return low > 0 and self.battery.capacity_mah - self.battery.consumed_mah < low

    def _current(self) -> float:
        b = self.spec.battery
        if not self.armed:
            return 0.2
        if self.state.on_ground:
            return b.idle_current_a
        s = self.state
        return b.hover_current_a * (1.0 + 0.02 * math.hypot(s.vx, s.vy) + 0.1 * max(0.0, s.vz))

    def _auto_disarm(self, now: float) -> None:
        if not self.armed or not self.state.on_ground:
            self._landed_since = None
            return
        taking_off = self.target is not None and self.target[2] > 0.3
        if self.mode in (Mode.LAND, Mode.RTL) and self._landed_since is not None:
            self.disarm()
            return
        if self._landed_since is None:
            self._landed_since = now
        delay = self.params.get("DISARM_DELAY")
        if delay and not taking_off and self.mode is not Mode.AUTO and now - self._landed_since > delay:
            self._text(6, "Auto disarm")
            self.disarm()

    def _text(self, severity: int, text: str) -> None:
        self._pending.texts.append((severity, text))
