"""The drone as part of a simulated world: autopilot + MAVLink face + camera, stepped with the world's clock."""
from __future__ import annotations

import numpy as np

from agents.geometry.geodesy import LocalFrame
from agents.wire.frame import pack_frame
from sim_backends.world.autopilot import Autopilot
from sim_backends.world.camera_feed import CameraFeed
from sim_backends.adapters.mavlink_vehicle import MavlinkVehicle
from sim_backends.config.scenario import Scenario
from sim_backends.world import SimWorld

AUTOPILOT_HZ = 50.0


class SimulatedDrone:
    def __init__(self, scenario: Scenario, mavlink_url: str, rng: np.random.Generator, signing_key: bytes | None = None):
        o = scenario.world.origin
        self.id = scenario.drone.id
        self.autopilot = Autopilot(scenario.drone)
        self.vehicle = MavlinkVehicle(self.autopilot, LocalFrame(o.lat_deg, o.lon_deg, o.alt_m), mavlink_url, signing_key)
        self.camera = CameraFeed(scenario, rng, np.random.default_rng(scenario.scenario.seed))
        self._next_ap = 0.0
        self._next_frame = 0.0

    def step(self, now: float, dt: float, world: SimWorld) -> bytes | None:
        """Advance to ``now``; returns a packed camera frame when one is due."""
        if now + 1e-9 >= self._next_ap:
            ap_dt = 1.0 / AUTOPILOT_HZ
            self._next_ap = max(self._next_ap + ap_dt, now)
            self.vehicle.poll(now)
            events = self.autopilot.step(now, ap_dt)
            self.vehicle.publish(now, events)
        if now + 1e-9 < self._next_frame:
            return None
        self._next_frame = max(self._next_frame + 1.0 / self.camera.spec.rate_hz, now)
        obstacles = [(name, poly.array) for name, poly in world.obstacles_from_air()]
        robots = [(rid, r.state.x, r.state.y, r.state.yaw) for rid, r in world.robots.items()]
        header, jpeg = self.camera.frame(now, self.autopilot.state, obstacles, robots)
        return pack_frame(header, jpeg)

    def close(self) -> None:
        self.vehicle.close()
