"""The station process's runtime: a `Station` wired to the bus, on the fleet clock.

Bus callbacks (robot states, presence, scans, collisions) feed the station under a lock;
the loop thread steps it at ``loop_hz`` and publishes its slot commands, heartbeat and
group command.  The API reads and commands the station through the same lock.  Each event
of the station's log becomes a line of the process log; the runtime itself records what
reaches it from outside the station: the drone's mode changes, map updates, collisions.
"""
from __future__ import annotations

import logging
import secrets
import threading
import time
from collections import Counter

from agents.transport.bus import Bus
from agents.runtime.build_info import installed_version
from agents.runtime.clock import BusClock, Clock, WallClock, run_periodic
from agents.runtime.service_notify import ServiceNotifier
from agents.wire.agent_info import AgentInfo
from agents.wire.keys import FleetKeys
from agents.wire.messages import CameraFix, CollisionEvent, LidarScan, RobotState, SimClock
from fleetd.drone import DroneTelemetry
from fleetd.config import StationConfig
from fleetd.runtime.mission_store import MissionStore
from fleetd.runtime.table_thread import run_beside
from fleetd.station import Station
from fleetd.station.events import DroneModeChanged, DroneTelemetryProblem

log = logging.getLogger(__name__)


class StationRuntime:
    def __init__(self, cfg: StationConfig, bus: Bus | None = None, notifier: ServiceNotifier | None = None):
        self.cfg = cfg
        # systemd's READY (sent by the API server once it listens) and watchdog, petted by the loop
        self.notifier = notifier or ServiceNotifier()
        self.bus = bus or Bus(cfg.bus)
        self.keys = FleetKeys(cfg.bus.fleet)
        # a new session's epoch: agents follow it from the heartbeat and refuse other sessions' commands
        epoch, version = secrets.randbits(62), installed_version()
        self.lock = threading.RLock()
        self.clock: Clock = WallClock() if cfg.clock == "wall" else BusClock()
        self.recorder = None
        if cfg.recording.enabled or cfg.recording.foxglove_port is not None:
            from fleetd.recording.station_recorder import StationRecorder
            from fleetd.station.input_tape import TapedStation

            self.recorder = StationRecorder(cfg, epoch, version, "bus", files=cfg.recording.enabled)
            self.station = TapedStation(cfg, self.recorder.tape, stopwatch=time.perf_counter, epoch=epoch,
                                        version=version, background_tables=run_beside)
            self._tap_bus()
        else:
            self.station = Station(cfg, stopwatch=time.perf_counter, epoch=epoch, version=version,
                                   background_tables=run_beside)
        self.scans: Counter[str] = Counter()
        self.sim_online = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._events_logged = 0     # the station's event log, read with a cursor
        self.ticks = 0              # station steps so far: the API builds its /fleet body once per step
        self._drone_seen: tuple = ()
        self._drone_problems: dict[str, str] = {}     # what was last reported per stream / setting
        # The mission outlives the process: restored (held in stop) from the data directory.
        self.store = MissionStore(cfg.data_path(), cfg.station_id)
        self._saved_seq, self._saved_at = -1, -float("inf")
        snap = self.store.load()
        if snap is not None:
            self.station.restore(snap, 0.0)
        if isinstance(self.clock, BusClock):
            bus_clock = self.clock
            self.bus.subscribe(self.keys.sim_clock, SimClock, lambda _k, m: bus_clock.update(m.stamp_s, m.speed_factor, m.period_s, m.epoch))
            bus_clock.on_reset.append(self._on_clock_reset)
        self.bus.subscribe(self.keys.robot_state("*"), RobotState, self._on_state)
        self.bus.subscribe(self.keys.robot_scan("*"), LidarScan, self._on_scan)
        self.bus.subscribe(self.keys.robot_info("*"), AgentInfo, self._on_agent_info)
        self.bus.subscribe(self.keys.sim_collision, CollisionEvent, self._on_collision)
        self.bus.watch_presence(self.keys.alive_all, self._on_presence)
        self.drone_link = None
        self.drone = None
        if cfg.drone is not None:
            self._start_drone(cfg)
        self.map = None
        self.camera_fixes: dict[str, CameraFix] = {}   # the last fix of each robot seen from above
        if cfg.mapping.enabled:
            from fleetd.runtime.map_service import MapService

            self.map = MapService(cfg, self._frame_source(cfg), self._on_placement, self._robot_positions,
                                  self._on_map_layers, self.store)

    def _tap_bus(self) -> None:
        """Every recorded bus message fleetd puts or decodes, through the bus's tap (no subscriptions
        of its own: each would cost every message another delivery), and the simulator's truth,
        which fleetd does not read otherwise (at ``recording.pose_hz``).  Drone frames come through
        the frame source's tap."""
        rec = self.recorder
        self.bus.tap = rec.bus_tap(self.now)

        def on_truth(key: str, payload: bytes) -> None:      # at the recording's pose rate
            now = self.now()
            if rec.due("truth", now):
                rec.bus_bytes(key, payload, now)

        self.bus.subscribe_raw(self.keys.sim_truth, on_truth)

    def _on_map_layers(self, layers) -> None:
        """The drone map's obstacles go into the planning layer (routes through them are re-planned);
        when due, the map is tied to the leader's SLAM map (S5), off the station's lock."""
        if self.recorder is not None:
            self.recorder.map_layers(layers, self.now())
        with self.lock:
            self.station.on_map_layers(list(layers.obstacles_m), self.map.version, self.map.frames_used, self.now())
        outcome = self.map.tie_to_slam(layers, self._slam_map)
        if outcome is not None:
            with self.lock:
                self.station.on_map_tie(outcome, self.now())

    def _slam_map(self, keyframes: int):
        with self.lock:            # a snapshot: its map is drawn after the lock is let go
            return self.station.slam_map(keyframes)

    def _robot_positions(self) -> list[tuple[float, float]]:
        with self.lock:
            return self.station.fleet.positions()

    def _frame_source(self, cfg: StationConfig):
        if cfg.mapping.video_url is None:
            from fleetd.frames.bus import BusFrameSource

            rec = self.recorder
            tap = (lambda key, payload: rec.camera_frame(key, payload, self.now())) if rec is not None else None
            return BusFrameSource(self.bus, tap=tap)
        from fleetd.perception.camera_model import CameraModel
        from fleetd.frames.posed import TelemetryPosedSource
        from fleetd.frames.video import VideoFrameSource

        c = cfg.drone.camera
        return TelemetryPosedSource(VideoFrameSource(cfg.mapping.video_url), self.drone_link,
                                    CameraModel(c.width_px, c.height_px, c.fx_px, c.fy_px))

    def _on_placement(self, frame, placement) -> None:
        """Send each robot seen in a frame its camera fix (S11) and keep the last one for the fleet state."""
        if not placement.fixes:
            return
        with self.lock:
            fixes = self.station.camera_fixes(placement, frame.source or "drone")
        for msg in fixes:
            self.bus.publish(self.keys.robot_camera_fix(msg.robot_id), msg, reliable=True)
            with self.lock:
                self.camera_fixes[msg.robot_id] = msg

    def _start_drone(self, cfg: StationConfig) -> None:
        from agents.geometry.geodesy import LocalFrame
        from fleetd.perception.camera_model import CameraModel
        from fleetd.drone_guidance.escort import EscortParams
        from fleetd.drone.mavlink_link import MavlinkDroneLink, load_signing_key
        from fleetd.runtime.drone_supervisor import DroneSupervisor, TakeoffLimits

        d, o = cfg.drone, cfg.map.origin
        key = load_signing_key(d.signing_key_file) if d.signing_key_file else None
        self.drone_link = MavlinkDroneLink(d.url, LocalFrame(o.lat_deg, o.lon_deg, o.alt_m), target_system=d.system_id,
                                           heartbeat_timeout_s=d.heartbeat_timeout_s,
                                           gcs_heartbeat_hz=d.gcs_heartbeat_hz, signing_key=key, streams=d.streams,
                                           stale_after_s=d.stale_after_s)
        cam = CameraModel(d.camera.width_px, d.camera.height_px, d.camera.fx_px, d.camera.fy_px)
        link = self.drone_link
        if self.recorder is not None:
            from fleetd.recording.drone_commands import RecordedDroneLink

            rec = self.recorder
            link = RecordedDroneLink(link, lambda name, args, error: rec.drone_command(self.now(), name, args, error))
        self.drone = DroneSupervisor(link, cam, self._group_for_escort, EscortParams(**d.escort.model_dump()),
                                     setpoint_hz=d.setpoint_hz, takeoff_alt_m=d.takeoff_alt_m,
                                     limits=TakeoffLimits(d.ready_timeout_s, d.climb_timeout_s, d.airborne_alt_m),
                                     home_m=d.home_m)

    def _group_for_escort(self) -> tuple[list[tuple[float, float]], float]:
        """Positions of the online robots and the leader's heading (ENU yaw)."""
        with self.lock:
            robots = self.station.fleet.active()
            leader = self.station.fleet.leader()
            pts = [(r.state.pose.x_m, r.state.pose.y_m) for r in robots]
            return pts, (leader.state.pose.yaw_rad if leader else float("nan"))

    def now(self) -> float:
        return self.clock.now()

    def _on_state(self, key: str, msg: RobotState) -> None:
        if self.keys.robot_id_from(key) != msg.robot_id:
            self.bus.drops.count(key, "wrong_robot", f"robot_id {msg.robot_id!r} does not match its key")
            return
        with self.lock:
            self.station.on_robot_state(msg, self.now())

    def _on_agent_info(self, key: str, msg: AgentInfo) -> None:
        if self.keys.robot_id_from(key) != msg.robot_id:
            self.bus.drops.count(key, "wrong_robot", f"robot_id {msg.robot_id!r} does not match its key")
            return
        with self.lock:
            self.station.on_agent_info(msg, self.now())

    def _on_scan(self, key: str, msg: LidarScan) -> None:
        if self._stop.is_set():          # closing: the bus goes next, and the scan's SLAM fix with it
            return
        with self.lock:
            if msg.robot_id in self.scans or len(self.scans) < len(self.station.fleet.robots) + 1:
                self.scans[msg.robot_id] += 1      # bounded: a flood of forged ids is not kept
            fix = self.station.on_scan(msg, self.now())
        if fix is not None and not self._stop.is_set():
            self.bus.publish(self.keys.robot_slam_fix(fix.robot_id), fix, reliable=True)

    def _on_collision(self, _key: str, ev: CollisionEvent) -> None:
        with self.lock:
            self.station.on_collision(ev.a, ev.b, ev.what, self.now())

    def _on_presence(self, key: str, alive: bool) -> None:
        if self.recorder is not None:
            self.recorder.presence(key, alive, self.now())
        with self.lock:
            if key == self.keys.alive_sim:
                self.sim_online = alive
                return
            rid = self.keys.robot_id_from(key)
            if rid is not None and key.startswith(self.keys.alive_agent("")):
                self.station.on_presence(rid, alive, self.now())

    def _note_drone(self, now: float) -> DroneTelemetry | None:
        """Record the drone's link, mode, arming, behaviour and phase when any of them changed, the
        supervisor's progress and failures, and telemetry that does not come (once per change);
        returns the link's telemetry it looked at."""
        t = self.drone_link.telemetry()
        seen = (t.link.value, t.mode, t.armed) if t is not None else ("connecting", None, None)
        seen += (self.drone.behaviour, self.drone.phase)
        if seen != self._drone_seen:
            self._drone_seen = seen
            self.station.events.record(DroneModeChanged(*seen), now)
        for event in self.drone.take_events():
            self.station.events.record(event, now)
        problems = {s.name: s.state for s in self.drone_link.streams() if s.state in ("missing", "refused", "no_answer")}
        fs_gcs = self.drone_link.params.get("FS_GCS_ENABLE")
        if fs_gcs == 0:
            problems["FS_GCS_ENABLE"] = "off"
        for name, state in problems.items():
            if self._drone_problems.get(name) != state:
                what = ("FS_GCS_ENABLE is 0 on the vehicle: it has no failsafe if fleetd goes away (docs/drone.md)"
                        if name == "FS_GCS_ENABLE" else f"{name} is {state.replace('_', ' ')}: asked for "
                        f"{self.drone_link.watch.wanted[name]:g} Hz")
                self.station.events.record(DroneTelemetryProblem(what), now)
        self._drone_problems = problems
        return t

    @staticmethod
    def _log_events(new) -> None:
        """Each new event of the station's log as one line of the process log (outside the lock)."""
        for logged in new:
            e = logged.event
            log.log(logging.WARNING if e.level == "warning" else logging.INFO, "t=%.2f %s", logged.stamp_s, e.summary())

    def tick(self) -> None:
        with self.lock:
            now = self.now()
            telemetry = self._note_drone(now) if self.drone is not None else None
            if self.station.route.tables_built():     # built beside the loop: in use from this step on
                self.station.on_planning_tables(now)
            out = self.station.step(now)
            self.ticks += 1
            if self.recorder is not None:
                self.recorder.after_step(self.station, now, (lambda: telemetry) if self.drone is not None else None)
            new = self.station.events.after(self._events_logged)
            if new:
                self._events_logged = new[-1].seq
        self._log_events(new)
        self._persist()
        for cmd in out.commands:
            self.bus.publish(self.keys.robot_cmd(cmd.robot_id), cmd, reliable=True)
        if out.heartbeat is not None:
            self.bus.publish(self.keys.station_heartbeat, out.heartbeat, reliable=True)
        if out.group is not None:
            self.bus.publish(self.keys.group_cmd, out.group, reliable=True)
        for req in out.rejoins:
            self.bus.publish(self.keys.robot_rejoin(req.robot_id), req, reliable=True)
        self.notifier.pet()

    def _on_clock_reset(self, now: float) -> None:
        log.warning("the simulator restarted (clock back at %.2f s)", now)
        with self.lock:
            self.station.on_clock_reset(now)

    def _persist(self) -> None:
        """Keep the mission in the store when the event log moved on (at most once a wall second)."""
        seq = self.station.events.last_seq
        wall = time.monotonic()
        if seq == self._saved_seq or wall - self._saved_at < 1.0:
            return
        with self.lock:
            snap, seq = self.station.snapshot(), self.station.events.last_seq
        try:
            self.store.save(snap, self.now())
        except Exception as exc:            # a full disk must not stop the station
            log.error("could not keep the mission in %s: %s", self.store.path, exc)
        self._saved_seq, self._saved_at = seq, wall

    def run(self) -> None:
        self.bus.declare_presence(self.keys.alive_station)
        run_periodic(self.clock, self.cfg.loop_hz, self._stop, self.tick,
                     lambda exc: log.error("station tick failed: %s", exc, exc_info=exc), on_wait=self.notifier.pet)

    def start(self) -> None:
        self._thread = threading.Thread(target=self.run, name="station", daemon=True)
        self._thread.start()
        if self.map is not None:
            self.map.start()

    def close(self) -> None:
        self.notifier.stopping()
        if self.map is not None:
            self.map.close()
        if self.drone is not None:
            self.drone.close()
            self.drone_link.close()
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._saved_at = -float("inf")
        self._persist()
        if self.recorder is not None:
            self.recorder.close()
        self.store.close()
        self.bus.close()
        self.notifier.close()
