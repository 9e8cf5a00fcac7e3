"""`SimDrone`: the simulated drone as a process of its own, stepped on the wall clock times a speed factor.

``fleet-sim drone --mavlink URL`` runs it: any ground station (QGroundControl, MAVProxy,
MAVSDK, fleetd) connects to it as to an ArduCopter SITL vehicle.
"""
from __future__ import annotations

import logging
import threading
import time
from typing import Callable

from agents.geometry.geodesy import LocalFrame
from fleetd.config import OriginConfig
from sim_backends.world.autopilot import Autopilot
from sim_backends.adapters.mavlink_vehicle import MavlinkVehicle
from sim_backends.config.scenario import DroneSpec

log = logging.getLogger(__name__)
STEP_HZ = 50.0


class SimDrone:
    def __init__(self, spec: DroneSpec, origin: OriginConfig, url: str, speed_factor: float = 1.0,
                 signing_key: bytes | None = None, withhold: tuple[str, ...] = ()):
        self.autopilot = Autopilot(spec)
        self.frame = LocalFrame(origin.lat_deg, origin.lon_deg, origin.alt_m)
        self.vehicle = MavlinkVehicle(self.autopilot, self.frame, url, signing_key, withhold)
        self._bystanders: list[Callable[[Autopilot, float], bool]] = []
        self.speed = speed_factor
        self.now = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def run(self) -> None:
        dt = 1.0 / STEP_HZ
        wall0 = time.perf_counter()
        log.info("simulated drone %s (system %d) on MAVLink at %.1fx real time", self.autopilot.spec.id,
                 self.autopilot.spec.system_id, self.speed)
        while not self._stop.is_set():
            self.now += dt
            self.vehicle.poll(self.now)
            self._bystanders = [b for b in list(self._bystanders) if not b(self.autopilot, self.now)]
            events = self.autopilot.step(self.now, dt)
            self.vehicle.publish(self.now, events)
            lag = self.now / self.speed - (time.perf_counter() - wall0)
            if lag > 0:
                self._stop.wait(lag)

    def bystander(self, act: Callable[[Autopilot, float], bool]) -> None:
        """Someone else at the vehicle (a second GCS, an RC pilot): ``act(autopilot, now)`` runs in
        the vehicle's own loop before each step until it returns True."""
        self._bystanders.append(act)

    def start(self) -> threading.Thread:
        self._thread = threading.Thread(target=self.run, name="sim-drone", daemon=True)
        self._thread.start()
        return self._thread

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self.stop()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        self.vehicle.close()
