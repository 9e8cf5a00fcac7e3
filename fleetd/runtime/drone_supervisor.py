"""`DroneSupervisor`: runs the drone behaviours over a `DroneLink` — survey, escort, return, land.

* survey: a lawnmower over an area (`fleetd.drone_guidance.survey`) uploaded as a mission and flown
  in AUTO (with a takeoff item when asked to arm and take off);
* escort: GUIDED setpoints, rate-limited, that hold station over the group
  (`fleetd.drone_guidance.escort`), recomputed from the robots' latest positions, at a constant
  altitude that only changes when the view needs it;
* return / land: RTL / LAND.

It never arms or takes off unless the request says so (``arm_and_takeoff``).  When the
link is lost it stops sending setpoints and reports it; the vehicle's own failsafe takes
over.  Errors are the link's typed errors (`CommandDenied`, `LinkDown`, ...).
"""
from __future__ import annotations

import logging
import math
import threading
from typing import Callable

from fleetd.drone import CommandDenied, DroneLink, LinkDown, LinkState
from fleetd.perception.camera_model import CameraModel
from fleetd.drone_guidance.escort import EscortParams, escort_target, hold_altitude
from fleetd.drone_guidance.survey import Survey, lawnmower

log = logging.getLogger(__name__)


class DroneSupervisor:
    def __init__(self, link: DroneLink, camera: CameraModel, group: Callable[[], tuple[list[tuple[float, float]], float]],
                 escort: EscortParams = EscortParams(), setpoint_hz: float = 2.0, takeoff_alt_m: float = 15.0):
        self.link = link
        self.camera = camera
        self.group = group                 # -> (robot positions, leader heading), under the caller's own lock
        self.escort_params = escort
        self.setpoint_period_s = 1.0 / setpoint_hz
        self.takeoff_alt_m = takeoff_alt_m
        self.behaviour = "idle"
        self.survey: Survey | None = None
        self.last_error = ""
        self.escort_alt_m: float | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="drone-behaviour", daemon=True)
        self._thread.start()

    def _require_link(self, what: str):
        t = self.link.telemetry()
        if t is None or t.link is not LinkState.CONNECTED:
            raise LinkDown(f"{what}: the drone link is {'connecting' if t is None else t.link.value}")
        return t

    def _airborne_or_takeoff(self, what: str, arm_and_takeoff: bool) -> bool:
        """Whether the vehicle was already flying; if not, arm and take off in GUIDED (when allowed)."""
        t = self._require_link(what)
        if not t.landed and t.armed:
            return True
        if not arm_and_takeoff:
            raise CommandDenied(what, "REFUSED", "the vehicle is on the ground; pass arm_and_takeoff to let fleetd "
                                                 "arm it and take off")
        self.link.set_mode("GUIDED")
        self.link.arm()
        self.link.takeoff(self.takeoff_alt_m)
        return False

    def start_survey(self, area: list[tuple[float, float]], alt_m: float, side_overlap: float, front_overlap: float,
                     arm_and_takeoff: bool = False) -> Survey:
        t = self._require_link("survey")
        on_ground = t.landed or not t.armed          # the vehicle's state first, then the (bounded) plan
        if on_ground and not arm_and_takeoff:
            raise CommandDenied("survey", "REFUSED", "the vehicle is on the ground; pass arm_and_takeoff to let "
                                                     "fleetd arm it and take off")
        survey = lawnmower(area, alt_m, self.camera, side_overlap, front_overlap)
        with self._lock:
            self.behaviour = "idle"   # no escort setpoints while the mission goes up
        self.link.upload_mission(survey.waypoints, takeoff_alt_m=alt_m if on_ground else None, end="rtl")
        if on_ground:
            self.link.set_mode("GUIDED")
            self.link.arm()
        self.link.set_mode("AUTO")
        with self._lock:
            self.behaviour, self.survey = "survey", survey
        return survey

    def start_escort(self, arm_and_takeoff: bool = False) -> None:
        if self._airborne_or_takeoff("escort", arm_and_takeoff):
            # already flying: escort setpoints need GUIDED.  (Right after our own takeoff the
            # telemetry may still show the old mode; asking again then must not be needed.)
            t = self.link.telemetry()
            if t is not None and t.mode != "GUIDED":
                self.link.set_mode("GUIDED")
        with self._lock:
            self.behaviour = "escort"
            self.escort_alt_m = None

    def land(self) -> None:
        self._require_link("land")
        with self._lock:
            self.behaviour = "land"
        self.link.land()

    def rtl(self) -> None:
        self._require_link("return")
        with self._lock:
            self.behaviour = "return"
        self.link.rtl()

    # ------------------------------------------------------------------ escort loop
    def _run(self) -> None:
        while not self._stop.wait(self.setpoint_period_s):
            with self._lock:
                escorting = self.behaviour == "escort"
            if not escorting:
                continue
            t = self.link.telemetry()
            if t is None or t.link is not LinkState.CONNECTED:
                continue   # link lost: no setpoints; the vehicle's failsafe decides
            try:
                robots, heading = self.group()
                if not robots or not math.isfinite(heading):
                    continue
                target = escort_target(robots, heading, self.camera, self.escort_params)
                self.escort_alt_m = alt = hold_altitude(self.escort_alt_m, target.alt_m)
                self.link.goto(target.x_m, target.y_m, alt, target.yaw_rad)
            except (LinkDown, CommandDenied, ValueError) as exc:
                self.last_error = str(exc)
                log.warning("escort setpoint not sent: %s", exc)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
