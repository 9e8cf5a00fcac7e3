"""`Autopilot`: an ArduCopter-like flight controller for the simulated drone (a component: no I/O).

It is as strict as ArduCopter 4.x on what a ground station meets (issue 15):

* Estimator: no GPS fix for ``estimator.gps_fix_s`` after boot, no EKF origin (so no
  position, no home) until ``estimator.origin_s``; modes that need a position (GUIDED, AUTO,
  LOITER, RTL) are refused until then ("Mode change to GUIDED failed: requires position").
  Arming in one of them waits for an absolute position, at ``estimator.arm_ready_s``
  ("Arm: Need Position Estimate" before): a GCS can be in GUIDED and still not arm.
* Arming: only landed, in STABILIZE / GUIDED / LOITER; each arming moves home to where the
  vehicle stands.  Landed and armed with nothing to do, it disarms by itself after
  DISARM_DELAY seconds.
* Take-off: NAV_TAKEOFF in GUIDED spools the motors up for ``SPOOL_S``, then climbs; the
  vehicle counts as landed (ArduCopter's ``land_complete``) until the spool-up ends.  A
  position target while it is still landed replaces the take-off, and guided position
  control keeps a landed vehicle on the ground: it sits, then disarms.
* AUTO: refused on the ground, armed, unless the mission starts with a take-off ("Auto:
  Missing Takeoff Cmd"); entered on the ground it waits for MAV_CMD_MISSION_START
  (`mission_start`, ArduCopter's ``auto_armed``).  A mission's RTL item is flown inside
  AUTO (climb, return, land, disarm): the mode never reads RTL.
* Failsafes: no GCS heartbeat for FS_GCS_TIMEOUT while flying -> FS_GCS_ENABLE's action
  (0 by default, as on the real vehicle); remaining capacity below BATT_LOW_MAH ->
  BATT_FS_LOW_ACT's action.
* Without an RC link STABILIZE holds position (ALT_HOLD-like), a simplification.

Positions are in the local ENU frame; ``z`` is height above the ground (home's level).
Times are simulated seconds; the first `step` is the boot.
"""
from __future__ import annotations

import math

from sim_backends.models.battery import BatteryState, drain
from sim_backends.models.drone_dynamics import DroneLimits, DroneState, step, velocity_towards
from sim_backends.models.autopilot_params import ParamSet
from sim_backends.config.scenario import DroneSpec

from sim_backends.world.autopilot_vocabulary import (  # noqa: F401  (re-exported: the autopilot's words)
    ARMABLE,
    FORCE_DISARM_MAGIC,
    NEEDS_POSITION,
    PREARM_FIRST_S,
    PREARM_PERIOD_S,
    SEVERITY_CRITICAL,
    SEVERITY_INFO,
    SEVERITY_WARNING,
    SPOOL_S,
    CommandDenied,
    Events,
    ItemKind,
    MissionItem,
    Mode,
)


class Autopilot:
    def __init__(self, spec: DroneSpec):
        self.spec = spec
        lim = spec.limits
        self.limits = DroneLimits(lim.speed_mps, lim.accel_mps2, lim.climb_mps, lim.descent_mps, lim.yaw_rate_radps)
        hx, hy = spec.home_m
        self.home = (hx, hy, 0.0)
        self.home_set = False                  # no home until the EKF has an origin
        self.state = DroneState(hx, hy, 0.0, yaw=spec.yaw_rad)
        b = spec.battery
        self.battery = BatteryState(b.capacity_mah, b.capacity_mah * (1.0 - b.initial_charge), b.cells)
        self.params = ParamSet()
        for name, value in spec.params.items():
            why = self.params.set(name, value)
            if why:
                raise ValueError(f"drone.params.{name}: {why}")
        self.mode = Mode.STABILIZE
        self.armed = False
        self.land_complete = True              # ArduCopter's landed flag
        self.auto_armed = False                # AUTO may fly its mission (set by MISSION_START, or airborne)
        self.target: tuple[float, float, float] | None = None
        self.target_yaw: float | None = None
        self.speed_override: float | None = None
        self.mission: list[MissionItem] = []
        self.mission_index = 0
        self._spool_left_s: float | None = None   # a take-off's spool-up under way
        self._rtl_phase = "climb"
        self._landed_since: float | None = None
        self._gcs_seen_at: float | None = None
        self.gcs_failsafe = False
        self.battery_failsafe = False
        self._boot_s: float | None = None
        self._t = 0.0
        self._origin_announced = False
        self._touched_down = False
        self._prearm_slot = -1
        self._pending = Events()

    # ------------------------------------------------------------------ estimator
    @property
    def uptime_s(self) -> float:
        return 0.0 if self._boot_s is None else self._t - self._boot_s

    @property
    def gps_fixed(self) -> bool:
        return self._boot_s is not None and self.uptime_s >= self.spec.estimator.gps_fix_s

    @property
    def position_ok(self) -> bool:
        """The EKF has an origin and a position (enough for the position modes)."""
        return self._boot_s is not None and self.uptime_s >= self.spec.estimator.origin_s

    @property
    def ekf_ready(self) -> bool:
        """The EKF has an absolute horizontal position: arming in a position mode is allowed."""
        return self._boot_s is not None and self.uptime_s >= self.spec.estimator.arm_ready_s

    def _update_estimator(self) -> None:
        if self.position_ok and not self._origin_announced:
            self._origin_announced = True
            self._text(SEVERITY_INFO, "EKF3 IMU0 origin set")
            self._text(SEVERITY_INFO, "EKF3 IMU0 is using GPS")
            self._set_home_here()

    def _set_home_here(self) -> None:
        s = self.state
        self.set_home(s.x, s.y, 0.0)

    def set_home(self, x: float, y: float, z: float) -> None:
        """Home in the local frame (MAV_CMD_DO_SET_HOME, the EKF origin, each arming)."""
        if not self.position_ok:
            raise CommandDenied("Set home: no position estimate")
        self.home = (x, y, z)
        self.home_set = True
        self._pending.home_changed = True

    # ------------------------------------------------------------------ state
    @property
    def landing(self) -> bool:
        """Descending to land: LAND, the last leg of RTL (the mode, or a mission's RTL item), a LAND item."""
        if self.mode is Mode.LAND or (self.mode is Mode.RTL and self._rtl_phase == "land"):
            return True
        item = self._current_item()
        return self.mode is Mode.AUTO and item is not None and (
            item.kind is ItemKind.LAND or (item.kind is ItemKind.RTL and self._rtl_phase == "land"))

    @property
    def taking_off(self) -> bool:
        return self.armed and self._spool_left_s is not None

    @property
    def flying(self) -> bool:
        return self.armed and not self.land_complete

    @property
    def prearm_ok(self) -> bool:
        """The pre-arm checks for the current mode pass (SYS_STATUS's MAV_SYS_STATUS_PREARM_CHECK)."""
        return self.armed or self._prearm_failure() is None

    def _prearm_failure(self) -> str | None:
        if self.mode not in ARMABLE:
            return "Mode not armable"
        if self._battery_low():
            return "Battery below BATT_LOW_MAH"
        if self.mode in NEEDS_POSITION and not self.ekf_ready:
            return "Need Position Estimate"
        return None

    def _prearm_display(self) -> None:
        """ArduCopter shows a failing pre-arm check every 30 s while disarmed (first 15 s after boot)."""
        if self.armed:
            return
        slot = int((self.uptime_s - PREARM_FIRST_S) // PREARM_PERIOD_S) if self.uptime_s >= PREARM_FIRST_S else -1
        if slot > self._prearm_slot:
            self._prearm_slot = slot
            why = self._prearm_failure()
            if why:
                self._text(SEVERITY_CRITICAL, f"PreArm: {why}")

    def _current_item(self) -> MissionItem | None:
        return self.mission[self.mission_index] if 0 <= self.mission_index < len(self.mission) else None

    # ------------------------------------------------------------------ commands
    def arm(self, now: float) -> None:
        if self.armed:
            return
        if self.mode not in ARMABLE:
            raise CommandDenied("Arm: Mode not armable", SEVERITY_CRITICAL)
        if self.mode in NEEDS_POSITION and not self.ekf_ready:
            raise CommandDenied("Arm: Need Position Estimate", SEVERITY_CRITICAL)
        if not self.land_complete:
            raise CommandDenied("Arm: vehicle is not landed", SEVERITY_CRITICAL)
        if self._battery_low():
            raise CommandDenied("Arm: Battery below BATT_LOW_MAH", SEVERITY_CRITICAL)
        self.armed = True
        self.auto_armed = False
        self._landed_since = now
        self._text(SEVERITY_INFO, "Arming motors")
        if self.position_ok:
            self._set_home_here()                 # as ArduCopter: home is where it armed

    def disarm(self, force: bool = False) -> None:
        if self.armed and not self.land_complete and not force:
            raise CommandDenied("Disarm: vehicle is flying (use force)")
        self.armed = False
        self.auto_armed = False
        self.target = None
        self._spool_left_s = None
        if force:
            self.land_complete = self.state.on_ground
        self._text(SEVERITY_INFO, "Disarming motors")

    def set_mode(self, mode: int) -> None:
        try:
            m = Mode(mode)
        except ValueError:
            raise CommandDenied(f"Mode change to {mode} failed: unknown mode "
                                f"(known: {', '.join(f'{x.value} {x.name}' for x in Mode)})") from None
        if m is self.mode:
            return   # as ArduCopter: asking for the mode it is in changes nothing (a takeoff under way goes on)
        if m in NEEDS_POSITION and not self.position_ok:
            raise CommandDenied(f"Mode change to {m.name} failed: requires position")
        if m is Mode.AUTO:
            nav = [i for i in self.mission if i.kind is not ItemKind.CHANGE_SPEED]
            if not nav:
                raise CommandDenied("Mode change to AUTO failed: init failed")
            if self.armed and self.land_complete and nav[0].kind is not ItemKind.TAKEOFF:
                self._text(SEVERITY_CRITICAL, "Auto: Missing Takeoff Cmd")
                raise CommandDenied("Mode change to AUTO failed: init failed")
        if m is Mode.RTL and self.land_complete:
            raise CommandDenied("Mode change to RTL failed: init failed")
        self._enter(m)

    def _enter(self, m: Mode) -> None:
        s = self.state
        if self._spool_left_s is not None and m is not Mode.GUIDED:
            self._spool_left_s = None          # a GUIDED take-off ends with the mode
        if m is Mode.LOITER or m is Mode.STABILIZE:
            self.target = (s.x, s.y, s.z)
        elif m is Mode.GUIDED:
            self.target = (s.x, s.y, s.z) if self.flying else None
        elif m is Mode.RTL:
            self._rtl_phase = "climb"
        elif m is Mode.AUTO:
            self.mission_index = min(self.mission_index, len(self.mission) - 1) if self.mission else 0
            self.auto_armed = self.flying      # on the ground it waits for MISSION_START
            self._rtl_phase = "climb"
        self.mode = m
        self._text(SEVERITY_INFO, f"Mode {m.name}")

    def mission_start(self) -> None:
        """MAV_CMD_MISSION_START: AUTO, and fly the mission even from the ground."""
        self.set_mode(Mode.AUTO)
        self.auto_armed = True

    def takeoff(self, alt_m: float) -> None:
        if not (0.5 <= alt_m <= 500.0):
            raise CommandDenied(f"Takeoff: altitude {alt_m:g} m out of range 0.5..500")
        if self.mode is not Mode.GUIDED:
            raise CommandDenied(f"Takeoff: mode {self.mode.name}, takeoff needs GUIDED")
        if not self.armed:
            raise CommandDenied("Takeoff: vehicle not armed")
        if not self.land_complete:
            raise CommandDenied("Takeoff: already flying")
        s = self.state
        self.target = (s.x, s.y, alt_m)
        self._spool_left_s = SPOOL_S

    def goto(self, x: float, y: float, z: float, yaw: float | None = None) -> None:
        """A GUIDED position target (SET_POSITION_TARGET_*, DO_REPOSITION).

        While the vehicle is landed the target replaces any take-off under way and the vehicle
        stays on the ground, as ArduCopter's guided position control does."""
        if not self.armed:
            raise CommandDenied("Guided target refused: vehicle not armed")
        if not (0.5 <= z <= 500.0):
            raise CommandDenied(f"Guided target refused: altitude {z:g} m out of range 0.5..500")
        if self.mode is not Mode.GUIDED:
            self.set_mode(Mode.GUIDED)
        self._spool_left_s = None
        if self.land_complete:
            self.target = None
            return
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
        self.set_mode(Mode.RTL)

    def set_mission(self, items: list[MissionItem]) -> None:
        if self.mode is Mode.AUTO and self.flying:
            raise CommandDenied("Mission upload refused while flying it in AUTO")
        self.mission = list(items)
        self.mission_index = 0

    def gcs_heartbeat(self, now: float) -> None:
        self._gcs_seen_at = now
        if self.gcs_failsafe:
            self.gcs_failsafe = False
            self._text(SEVERITY_INFO, "GCS Failsafe Cleared")

    # ------------------------------------------------------------------ the loop
    def step(self, now: float, dt: float) -> Events:
        if self._boot_s is None:
            self._boot_s = now - dt
        self._t = now
        self._update_estimator()
        self._prearm_display()
        self._check_failsafes(now)
        self._spool(dt)
        v_cmd, yaw_cmd = self._guidance(now)
        if not self.armed or (self.land_complete and v_cmd[2] <= 0.0):
            v_cmd = (0.0, 0.0, min(0.0, v_cmd[2]) if not self.state.on_ground else 0.0)
        self.state = step(self.state, v_cmd, yaw_cmd, self.limits, dt)
        self._land_detector()
        current = self._current()
        self.battery = drain(self.battery, current, dt)
        self._auto_disarm(now)
        out, self._pending = self._pending, Events()
        return out

    def _spool(self, dt: float) -> None:
        """A take-off's spool-up: landed until it ends, then the climb clears ``land_complete``."""
        if self._spool_left_s is None:
            return
        if not self.armed:
            self._spool_left_s = None
            return
        self._spool_left_s -= dt
        if self._spool_left_s <= 0.0 and self.land_complete:
            self.land_complete = False

    def _land_detector(self) -> None:
        """Landed again on touching the ground; a take-off is under way until 0.5 m up."""
        s = self.state
        if not self.land_complete and s.on_ground and self._spool_left_s is None:
            self.land_complete = True
            self._touched_down = True
        if self._spool_left_s is not None and not self.land_complete and s.z > 0.5:
            self._spool_left_s = None

    def _speed(self) -> float:
        return min(self.speed_override or self.params.get("WPNAV_SPEED") / 100.0, self.limits.speed)

    def _fly_to(self, tx: float, ty: float, tz: float) -> tuple[float, float, float]:
        return velocity_towards(self.state, tx, ty, tz, self.limits, self._speed())

    def _guidance(self, now: float) -> tuple[tuple[float, float, float], float | None]:
        s = self.state
        if not self.armed:
            return (0.0, 0.0, 0.0), None
        if self.land_complete and self._spool_left_s is not None:
            return (0.0, 0.0, 0.0), None        # spooling up on the ground
        m = self.mode
        if m is Mode.LAND:
            return self._land_velocity(), None
        if m is Mode.RTL:
            return self._rtl_velocity(), None
        if m is Mode.AUTO:
            return self._auto_velocity(), None
        if self.target is None or (self.land_complete and self._spool_left_s is None):
            return (0.0, 0.0, 0.0), None        # landed: guided position control keeps it on the ground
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
        if not self.auto_armed:
            return (0.0, 0.0, 0.0)              # AUTO on the ground waits for MISSION_START
        while self.mission_index < len(self.mission):
            item = self.mission[self.mission_index]
            if item.kind is ItemKind.CHANGE_SPEED:
                self.speed_override = item.speed
                self._reach()
                continue
            if item.kind is ItemKind.TAKEOFF:
                if self.land_complete and self._spool_left_s is None:
                    self._spool_left_s = SPOOL_S
                    return (0.0, 0.0, 0.0)
                if s.z >= item.z - 0.3:
                    self._reach()
                    continue
                return (0.0, 0.0, self.limits.climb)
            if item.kind is ItemKind.WAYPOINT:
                if math.dist((s.x, s.y, s.z), (item.x, item.y, item.z)) < 1.0:
                    self._reach()
                    self._rtl_phase = "climb"
                    continue
                return self._fly_to(item.x, item.y, item.z)
            if item.kind is ItemKind.RTL:
                # Flown inside AUTO, as ArduCopter does: the mode stays AUTO to the landing.
                return self._rtl_velocity()
            if item.kind is ItemKind.LAND:
                if not math.isnan(item.x) and math.hypot(item.x - s.x, item.y - s.y) > 0.5:
                    return self._fly_to(item.x, item.y, s.z)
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
            self._text(SEVERITY_CRITICAL, "GCS Failsafe")
            self._failsafe_action({1: Mode.RTL, 5: Mode.LAND, 100: Mode.LOITER}.get(action, Mode.RTL))
        if not self.battery_failsafe and self._battery_low():
            self.battery_failsafe = True
            self._text(SEVERITY_CRITICAL, "Battery Failsafe")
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
        if self.land_complete:
            return b.idle_current_a
        s = self.state
        return b.hover_current_a * (1.0 + 0.02 * math.hypot(s.vx, s.vy) + 0.1 * max(0.0, s.vz))

    def _auto_disarm(self, now: float) -> None:
        """Landed and armed: disarm at once in LAND / RTL or after a mission's landing, else
        after DISARM_DELAY with nothing to do (ArduCopter's auto-disarm)."""
        touched_down, self._touched_down = self._touched_down, False
        if not self.armed or not self.land_complete or self._spool_left_s is not None:
            self._landed_since = None
            return
        if self.mode in (Mode.LAND, Mode.RTL):
            self.disarm()
            return
        if touched_down and self.mode is Mode.AUTO:
            if self._current_item() is not None:
                self._reach()                    # the mission's LAND / RTL item is done
            self.disarm()
            return
        if self._landed_since is None:
            self._landed_since = now
        delay = self.params.get("DISARM_DELAY")
        if delay and now - self._landed_since > delay:
            self._text(SEVERITY_INFO, "Auto disarm")
            self.disarm()

    def _text(self, severity: int, text: str) -> None:
        self._pending.texts.append((severity, text))
