"""The drone in the in-process runtime: the simulated autopilot flown by the station's escort
behaviour, its camera's frames mapped by the station's map service, all on the simulated clock.

What the distributed runtime does over MAVLink and the bus (`fleetd.runtime.drone_supervisor`,
`fleetd.runtime.map_service`), done here by direct calls so a headless run stays
deterministic: once the mission starts and the autopilot's EKF is ready to arm, the drone arms
and takes off in GUIDED, and is sent position targets only once airborne (ArduCopter drops a
take-off for a target that arrives while it is still landed); every
``setpoint_hz`` it is sent the escort target over the group (`escort_target`, ahead of the
leader so its camera surveys the route before the group reaches it); each camera frame
(rendered from the world with the camera's noise) goes through the same `MapService.process`
as the station's: mosaic, obstacles, robot sightings.  The derived obstacles reach the
station's planning layer, the sightings the agents as camera fixes.
"""
from __future__ import annotations

import logging

import cv2
import numpy as np

from agents.wire.frame import pack_frame
from agents.wire.messages import CameraFix
from fleetd.config import StationConfig
from fleetd.drone_guidance.escort import EscortParams, escort_target, hold_altitude
from fleetd.frames import Frame
from fleetd.perception.camera_model import CameraModel
from fleetd.runtime.map_service import MapService
from fleetd.station import Station
from sim_backends.config.scenario import Scenario
from sim_backends.world import SimWorld
from sim_backends.world.autopilot import Autopilot, CommandDenied, Mode
from sim_backends.world.camera_feed import CameraFeed

log = logging.getLogger(__name__)
AUTOPILOT_HZ = 50.0
AIRBORNE_M = 2.0       # escort targets only above this height, as fleetd's supervisor does


class _NoSource:
    """The map service's frame source, unused: frames are handed to `MapService.process`."""

    def next_frame(self, timeout_s: float) -> None:
        return None

    def close(self) -> None:
        pass


class InProcessDrone:
    def __init__(self, scenario: Scenario, cfg: StationConfig, rng: np.random.Generator, recorder=None):
        """``recorder``: a `StationRecorder` its frames and map layers go to, as fleetd's do."""
        self.recorder = recorder
        spec = scenario.drone
        self.autopilot = Autopilot(spec)
        self.camera = CameraFeed(scenario, rng, np.random.default_rng(scenario.scenario.seed))
        c = spec.camera
        self.model = CameraModel(c.width_px, c.height_px, c.fx_px, c.fy_px)
        self.escort = EscortParams(**cfg.drone.escort.model_dump()) if cfg.drone is not None else EscortParams()
        self.setpoint_period_s = 1.0 / (cfg.drone.setpoint_hz if cfg.drone is not None else 2.0)
        self.map = MapService(cfg, _NoSource())
        self._next_ap = self._next_frame = self._next_setpoint = 0.0
        self._alt: float | None = None
        self._version = 0
        self.frames = 0

    @property
    def frames_placed(self) -> int:
        return self.map.frames_used

    def step(self, now: float, world: SimWorld, station: Station) -> list[CameraFix]:
        """Advance to ``now``; returns the camera fixes of a frame taken now (else none)."""
        ap = self.autopilot
        ap.gcs_heartbeat(now)
        if now + 1e-9 >= self._next_ap:
            dt = 1.0 / AUTOPILOT_HZ
            self._next_ap = max(self._next_ap + dt, now)
            ap.step(now, dt)
        if now + 1e-9 >= self._next_setpoint:
            self._next_setpoint = now + self.setpoint_period_s
            self._guide(now, station)
        if now + 1e-9 < self._next_frame or not ap.flying:
            return []
        self._next_frame = max(self._next_frame + 1.0 / self.camera.spec.rate_hz, now)
        return self._frame(now, world, station)

    def _guide(self, now: float, station: Station) -> None:
        """Take off once the mission runs, then hold the escort station over the group."""
        ap = self.autopilot
        robots = station.fleet.active()
        leader = station.fleet.leader()
        if not robots or leader is None or leader.state is None:
            return
        target = escort_target([(r.state.pose.x_m, r.state.pose.y_m) for r in robots if r.state is not None],
                               leader.state.pose.yaw_rad, self.model, self.escort)
        self._alt = hold_altitude(self._alt, target.alt_m)
        try:
            if not ap.armed:
                if not ap.ekf_ready:
                    return                      # no absolute position yet: arming would be refused
                if ap.mode is not Mode.GUIDED:
                    ap.set_mode(Mode.GUIDED)
                ap.arm(now)
                ap.takeoff(self._alt)
            elif ap.flying and ap.state.z >= AIRBORNE_M:
                ap.goto(target.x_m, target.y_m, self._alt, target.yaw_rad)
        except CommandDenied as exc:          # e.g. a target while still on the ground: next time
            log.debug("drone: %s", exc)

    def _frame(self, now: float, world: SimWorld, station: Station) -> list[CameraFix]:
        obstacles = [(name, poly.array) for name, poly in world.obstacles_from_air()]
        robots = [(rid, r.state.x, r.state.y, r.state.yaw) for rid, r in world.robots.items()]
        header, jpeg = self.camera.frame(now, self.autopilot.state, obstacles, robots)
        if self.recorder is not None:
            self.recorder.camera_frame(self.recorder.keys.drone_frame(header.drone_id),
                                       lambda: pack_frame(header, jpeg), now)
        image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
        frame = Frame(header.stamp_s, image, header.x_m, header.y_m, header.z_m, header.yaw_rad, header.roll_rad,
                      header.pitch_rad, header.seq, self.model, header.drone_id)
        self.map.robots_xy = station.fleet.positions
        placement = self.map.process(frame)
        self.frames += 1
        if self.map.version != self._version and self.map.layers is not None:
            self._version = self.map.version
            if self.recorder is not None:
                self.recorder.map_layers(self.map.layers, now)
            station.on_map_layers(list(self.map.layers.obstacles_m), self.map.version, self.map.frames_used, now)
            outcome = self.map.tie_to_slam(self.map.layers, station.slam_map)
            if outcome is not None:
                station.on_map_tie(outcome, now)
        return station.camera_fixes(placement, header.drone_id)
