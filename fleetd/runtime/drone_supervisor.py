"""`DroneSupervisor`: runs the drone behaviours over a `DroneLink` — survey, escort, return, land.

* survey: a lawnmower over an area (`fleetd.drone_guidance.survey`) uploaded as a mission
  ending with RTL, flown in AUTO;
* escort: GUIDED setpoints, rate-limited, that hold station over the group
  (`fleetd.drone_guidance.escort`), at a constant altitude that only changes when the view needs it;
* return / land: RTL / LAND.

Each behaviour has a ``phase``.  From the ground (only with the request's ``arm_and_takeoff``)
it goes the way ArduCopter needs (issue 15): ``waiting_for_vehicle`` until the vehicle can be
armed (link, a position with a fix and an EKF origin, its pre-arm checks; ``progress`` says
what it waits for, with the vehicle's own words), then GUIDED, arm, and NAV_TAKEOFF (escort)
or AUTO and MAV_CMD_MISSION_START (survey); ``taking_off`` until it is ``airborne_alt_m``
above home, and only then ``flying`` (escort setpoints start: one sent while the vehicle is
still landed cancels its take-off).  A vehicle that disarms on the ground, does not climb
within ``climb_timeout_s`` or is never ready within ``ready_timeout_s`` fails the behaviour
(``phase`` "failed", ``last_error`` and a ``drone_failed`` event, with the vehicle's reason);
a step the vehicle refuses puts its mode back as it was.  A survey's RTL item is flown
inside AUTO: MISSION_CURRENT reaching it is ``returning``.  Once the vehicle has landed and
disarmed, the behaviour returns to ``idle``.  After each arming home has moved to the
arming point (ArduCopter does that); with ``home_m`` set, fleetd sets it back there.

It never arms or takes off unless the request says so.  When the link is lost it stops
sending setpoints; the vehicle's own failsafe takes over.  Errors are the link's typed errors.
Events for the station's log queue in ``events`` for the runtime to record.
"""
from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Callable

from fleetd.drone import CommandDenied, DroneLink, DroneLinkError, DroneTelemetry, Flight, LinkDown, LinkState
from fleetd.drone.telemetry_book import arming_readiness
from fleetd.drone_guidance.escort import EscortParams, escort_target, hold_altitude
from fleetd.drone_guidance.survey import Survey, lawnmower
from fleetd.perception.camera_model import CameraModel
from fleetd.station.events import DroneBehaviourFailed, DroneProgress, Event

log = logging.getLogger(__name__)

WAITING, TAKING_OFF, FLYING, RETURNING, LANDING, FAILED = (
    "waiting_for_vehicle", "taking_off", "flying", "returning", "landing", "failed")
ARM_RETRY_S = 2.0
TICK_S = 0.1


@dataclass(frozen=True)
class TakeoffLimits:
    """How long to wait for readiness and the climb (station s), and the height (m above home) that is airborne."""

    ready_timeout_s: float = 120.0
    climb_timeout_s: float = 30.0
    airborne_alt_m: float = 2.0


class DroneSupervisor:
    def __init__(self, link: DroneLink, camera: CameraModel, group: Callable[[], tuple[list[tuple[float, float]], float]],
                 escort: EscortParams = EscortParams(), setpoint_hz: float = 2.0, takeoff_alt_m: float = 15.0,
                 limits: TakeoffLimits = TakeoffLimits(), home_m: tuple[float, float] | None = None):
        self.link = link
        self.camera = camera
        self.group = group                 # -> (robot positions, leader heading), under the caller's own lock
        self.escort_params = escort
        self.setpoint_period_s = 1.0 / setpoint_hz
        self.takeoff_alt_m = takeoff_alt_m
        self.limits = limits
        self.home_m = home_m
        self.behaviour = "idle"
        self.phase = ""
        self.progress = ""
        self.survey: Survey | None = None
        self.rtl_seq: int | None = None    # the survey mission's RTL item (MISSION_CURRENT numbering)
        self.last_error = ""
        self.escort_alt_m: float | None = None
        self.events: list[Event] = []      # for the station's log; the runtime takes them
        self._deadline = 0.0
        self._retry_at = 0.0
        self._mode_before: str | None = None
        self._seen_armed = False
        self._next_setpoint = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="drone-behaviour", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ requests (API threads)
    def _require_link(self, what: str) -> DroneTelemetry:
        t = self.link.telemetry()
        if t is None or t.link is not LinkState.CONNECTED:
            raise LinkDown(f"{what}: the drone link is {'connecting' if t is None else t.link.value}")
        return t

    @staticmethod
    def _flying(t: DroneTelemetry) -> bool:
        return t.armed and t.landed is False

    def _refuse_if_launching(self, what: str) -> None:
        with self._lock:
            busy = self.phase in (WAITING, TAKING_OFF)
            behaviour = self.behaviour
        if busy and what != behaviour:
            raise CommandDenied(what, "REFUSED", f"the drone is taking off for {behaviour}; ask again once it is "
                                                 f"airborne, or land / return first")

    def _launch(self, behaviour: str, t: DroneTelemetry) -> None:
        """Start the way from the ground: wait for readiness, then arm and take off (the behaviour thread)."""
        with self._lock:
            self.behaviour, self.phase, self.last_error = behaviour, WAITING, ""
            self.progress = arming_readiness(t, self.link.streams()) or "ready: arming"
            self._deadline = time.monotonic() + self.limits.ready_timeout_s
            self._retry_at = 0.0
            self._mode_before = t.mode
            self.escort_alt_m = None

    def start_survey(self, area: list[tuple[float, float]], alt_m: float, side_overlap: float, front_overlap: float,
                     arm_and_takeoff: bool = False) -> Survey:
        t = self._require_link("survey")
        self._refuse_if_launching("survey")
        if t.landed is None and t.armed:
            raise CommandDenied("survey", "REFUSED", f"the vehicle is armed and its flight state is unknown "
                                                     f"({t.unavailable.get('landed', '')})")
        on_ground = not self._flying(t)
        if on_ground and not arm_and_takeoff:
            raise CommandDenied("survey", "REFUSED", "the vehicle is on the ground; pass arm_and_takeoff to let "
                                                     "fleetd arm it and take off")
        survey = lawnmower(area, alt_m, self.camera, side_overlap, front_overlap)
        with self._lock:
            self.behaviour, self.phase = "idle", ""   # no escort setpoints while the mission goes up
        self.link.upload_mission(survey.waypoints, takeoff_alt_m=alt_m if on_ground else None, end="rtl")
        with self._lock:
            self.survey = survey
            # ArduPilot's numbering: 0 is home, then the take-off (if any), the lanes, the RTL.
            self.rtl_seq = 1 + (1 if on_ground else 0) + len(survey.waypoints)
        if on_ground:
            self._launch("survey", t)
            return survey
        self.link.set_mode("AUTO")                    # a refusal leaves the mode as it was
        with self._lock:
            self.behaviour, self.phase, self.progress, self.last_error = "survey", FLYING, "flying the lanes", ""
        return survey

    def start_escort(self, arm_and_takeoff: bool = False) -> None:
        t = self._require_link("escort")
        with self._lock:
            if self.behaviour == "survey" and self.phase in (WAITING, TAKING_OFF):
                # the survey's take-off goes on; the escort takes over once airborne
                self.behaviour, self.escort_alt_m = "escort", None
                return
        if t.landed is None and t.armed:
            raise CommandDenied("escort", "REFUSED", f"the vehicle is armed and its flight state is unknown "
                                                     f"({t.unavailable.get('landed', '')})")
        if not self._flying(t):
            if not arm_and_takeoff:
                raise CommandDenied("escort", "REFUSED", "the vehicle is on the ground; pass arm_and_takeoff to let "
                                                         "fleetd arm it and take off")
            with self._lock:
                if self.behaviour == "escort" and self.phase in (WAITING, TAKING_OFF):
                    return                           # already on its way
            self._launch("escort", t)
            return
        if t.mode != "GUIDED":
            self.link.set_mode("GUIDED")               # escort setpoints need GUIDED
        with self._lock:
            self.behaviour, self.phase, self.progress, self.last_error = "escort", FLYING, "holding station", ""
            self.escort_alt_m = None

    def land(self) -> None:
        t = self._require_link("land")
        if not t.armed and t.landed is not False:
            self._idle("landed and disarmed")          # nothing to land: a launch not yet armed ends here
            return
        self.link.land()
        with self._lock:
            self.behaviour, self.phase, self.progress, self.last_error = "land", LANDING, "landing", ""

    def rtl(self) -> None:
        self._require_link("return")
        self.link.rtl()
        with self._lock:
            self.behaviour, self.phase, self.progress, self.last_error = "return", RETURNING, "returning home", ""

    @property
    def launching(self) -> bool:
        with self._lock:
            return self.phase in (WAITING, TAKING_OFF)

    # ------------------------------------------------------------------ the behaviour thread
    def _run(self) -> None:
        while not self._stop.wait(TICK_S):
            try:
                self._tick(time.monotonic())
            except Exception:                 # one bad step must not end the supervision
                log.exception("drone behaviour step failed")

    def _tick(self, now: float) -> None:
        with self._lock:
            behaviour, phase = self.behaviour, self.phase
        t = self.link.telemetry()
        if phase == WAITING:
            self._wait_ready(t, behaviour, now)
        elif phase == TAKING_OFF:
            self._watch_climb(t, behaviour, now)
        elif phase in (FLYING, RETURNING, LANDING) and t is not None and t.link is LinkState.CONNECTED:
            self._watch_flight(t, behaviour, phase)
            if behaviour == "escort" and phase == FLYING and now >= self._next_setpoint:
                self._next_setpoint = now + self.setpoint_period_s
                self._escort_setpoint()

    def _wait_ready(self, t: DroneTelemetry | None, behaviour: str, now: float) -> None:
        why = arming_readiness(t, self.link.streams())
        if why is not None:
            said = self.link.vehicle_text(now - 30.0, ("PreArm", "Arm"))
            with self._lock:
                self.progress = f"waiting: {why}" + (f" (vehicle: {said})" if said else "")
        if now > self._deadline:
            self._fail(behaviour, f"the vehicle was not ready to arm within {self.limits.ready_timeout_s:g} s: "
                                  f"{self.progress.removeprefix('waiting: ')}", restore=True)
        elif why is None and now >= self._retry_at:
            self._arm_and_launch(t, behaviour, now)

    def _arm_and_launch(self, t: DroneTelemetry, behaviour: str, now: float) -> None:
        try:
            if t.mode != "GUIDED":
                self.link.set_mode("GUIDED")
            self.link.arm()
        except CommandDenied as exc:
            # e.g. "Arm: Need Position Estimate": put the mode back and try again until the deadline
            self._restore_mode()
            with self._lock:
                self.progress = f"waiting: arming refused: {exc.reason or exc.result}; trying again"
            self._retry_at = now + ARM_RETRY_S
            return
        except DroneLinkError as exc:
            with self._lock:
                self.progress = f"waiting: {exc}"
            self._retry_at = now + ARM_RETRY_S
            return
        self._note(behaviour, "armed")
        self._home_after_arming(behaviour)
        try:
            if behaviour == "survey":
                self.link.set_mode("AUTO")
                self.link.mission_start()            # ArduCopter does not start AUTO on the ground without it
            else:
                self.link.takeoff(self.takeoff_alt_m)
        except DroneLinkError as exc:
            self._safe_disarm()
            self._fail(behaviour, f"the take-off was refused: {exc}", restore=True)
            return
        with self._lock:
            self.phase, self.progress = TAKING_OFF, "taking off"
            self._deadline = now + self.limits.climb_timeout_s
            self._seen_armed = False

    def _home_after_arming(self, behaviour: str) -> None:
        if self.home_m is None:
            self._note(behaviour, "home moved to the arming point (ArduCopter resets home at each arming)")
            return
        try:
            self.link.set_home(*self.home_m)
            self._note(behaviour, f"home set to ({self.home_m[0]:.1f}, {self.home_m[1]:.1f}) after arming")
        except DroneLinkError as exc:
            self._note(behaviour, f"home stays at the arming point: setting it was refused ({exc})")

    def _watch_climb(self, t: DroneTelemetry | None, behaviour: str, now: float) -> None:
        if t is not None and t.link is LinkState.CONNECTED:
            # The ARM's ACK comes before the heartbeat that shows it armed: a disarm counts once seen armed.
            self._seen_armed = self._seen_armed or t.armed
            if self._seen_armed and not t.armed:
                said = self.link.vehicle_text(now - self.limits.climb_timeout_s - 5.0)
                self._fail(behaviour, "the vehicle disarmed on the ground without taking off"
                                      + (f" (vehicle: {said})" if said else ""), restore=True)
                return
            if math.isfinite(t.rel_alt_m) and t.rel_alt_m >= self.limits.airborne_alt_m and t.flight in (
                    Flight.IN_AIR, Flight.TAKING_OFF):
                with self._lock:
                    self.phase = FLYING
                    self.progress = "flying the lanes" if behaviour == "survey" else "holding station"
                self._note(behaviour, f"airborne at {t.rel_alt_m:.1f} m above home")
                return
        if now > self._deadline:
            alt = f"{t.rel_alt_m:.1f} m" if t is not None and math.isfinite(t.rel_alt_m) else "unknown height"
            if t is not None and t.landed:
                self._safe_disarm()
            else:
                self._safe_land()
            self._fail(behaviour, f"the vehicle did not climb to {self.limits.airborne_alt_m:g} m within "
                                  f"{self.limits.climb_timeout_s:g} s (at {alt})", restore=bool(t and t.landed))

    def _watch_flight(self, t: DroneTelemetry, behaviour: str, phase: str) -> None:
        if behaviour == "survey" and phase == FLYING and self.rtl_seq is not None and t.mission_seq >= self.rtl_seq:
            with self._lock:
                self.phase, self.progress = RETURNING, "lanes flown: returning (the mission's RTL item, in AUTO)"
            self._note(behaviour, "the lanes are flown; the vehicle returns home in AUTO (the mission's RTL item)")
        if not t.armed and t.landed:
            self._idle("landed and disarmed")

    def _escort_setpoint(self) -> None:
        try:
            robots, heading = self.group()
            if not robots or not math.isfinite(heading):
                return
            target = escort_target(robots, heading, self.camera, self.escort_params)
            self.escort_alt_m = alt = hold_altitude(self.escort_alt_m, target.alt_m)
            self.link.goto(target.x_m, target.y_m, alt, target.yaw_rad)
        except (DroneLinkError, ValueError) as exc:
            self.last_error = str(exc)
            log.warning("escort setpoint not sent: %s", exc)

    # ------------------------------------------------------------------ outcomes
    def _note(self, behaviour: str, what: str) -> None:
        log.info("drone %s: %s", behaviour, what)
        with self._lock:
            self.events.append(DroneProgress(behaviour, what))

    def _idle(self, why: str) -> None:
        with self._lock:
            behaviour = self.behaviour
            if behaviour == "idle" and not self.phase:
                return
            self.behaviour, self.phase, self.progress = "idle", "", ""
            self.survey = None
            self.rtl_seq = None
            self.events.append(DroneProgress(behaviour, f"{why}: behaviour back to idle"))

    def _fail(self, behaviour: str, reason: str, restore: bool = False) -> None:
        log.warning("drone %s failed: %s", behaviour, reason)
        if restore:
            self._restore_mode()
        with self._lock:
            self.phase, self.progress, self.last_error = FAILED, "", reason
            self.events.append(DroneBehaviourFailed(behaviour, reason))

    def _restore_mode(self) -> None:
        """Put back the mode the vehicle had before fleetd started its launch (best effort; asking for the
        mode it is in changes nothing, and the heartbeat may not show our own change yet)."""
        before = self._mode_before
        t = self.link.telemetry()
        if before is None or t is None or t.armed:
            return
        try:
            self.link.set_mode(before)
        except (DroneLinkError, ValueError) as exc:
            log.warning("could not put the vehicle's mode back to %s: %s", before, exc)

    def _safe_disarm(self) -> None:
        t = self.link.telemetry()
        if t is not None and t.armed and t.landed:
            try:
                self.link.disarm()
            except DroneLinkError as exc:
                log.warning("could not disarm the vehicle on the ground: %s", exc)

    def _safe_land(self) -> None:
        try:
            self.link.land()
        except DroneLinkError as exc:
            log.warning("could not command LAND: %s", exc)

    def take_events(self) -> list[Event]:
        with self._lock:
            out, self.events = self.events, []
        return out

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
