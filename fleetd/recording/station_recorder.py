"""What a station runtime records: its inputs (the tape), the bus, its decisions, the Foxglove view.

One `StationRecorder` per station process (or in-process run).  Everything it is handed is
queued on the `McapSink` as values; encoding to JSON, protobuf and JPEG happens on the
sink's thread.  The calls come from the runtime:

* ``tape`` (the `TapedStation`'s, under the runtime's lock: its order is the station's);
* ``bus_tap`` (the bus's tap), ``bus_bytes`` / ``bus_message``: a bus message fleetd received
  or sent, on its key;
* ``presence``: a liveliness token appeared or went;
* ``after_step``: once per station step, under the lock: new events, a new plan, and at
  bounded rates the robots' poses, the drone, the obstacles and the occupancy;
* ``map_layers``, ``camera_frame``: the drone map's layers and frames, at bounded rates;
* ``audit``: an API request that commands something: who, what, the answer;
* ``drone_command``: a command fleetd sent the drone, and whether the link took it.

Channels and their schemas are in docs/recording.md.  Times are the fleet clock's (s), as
nanoseconds in the file.
"""
from __future__ import annotations

import json
import math
import platform
import secrets
import struct
import threading
import time
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np

from agents.wire.codec import encode
from agents.wire.keys import FleetKeys
from agents.wire.messages import WireModel
from fleetd.config import StationConfig
from fleetd.recording import foxglove_view as fx
from fleetd.recording.bus_topics import BusTopic, topic_of
from fleetd.recording.mcap_sink import ChannelSpec, McapSink
from fleetd.slam.log_odds import logit
from fleetd.station.input_tape import INPUT_KINDS, encode_input

FORMAT = "fleetd-recording/1"
INPUT_PREFIX = "/fleetd/input/"
# Inputs recorded as the bus message they came in (on their key, in their wire encoding): the bulk
# of the tape.  A scan handed over as an object (the in-process runtime's, ranges in float64,
# which the wire's float32 would round) goes on ``/fleetd/input/scan`` instead.
TAPED_ON_THE_BUS = {"robot_state": "robot/*/state", "agent_info": "robot/*/info", "scan": "robot/*/scan"}
TAPED_PATTERNS = frozenset(TAPED_ON_THE_BUS.values())
# The JSON of an input with no arguments, made once.
NO_ARGS = b'{"args":{}}'


def _timed(method):
    """Adds the CPU a call takes on its thread to ``self.handover_cpu_s`` (what recording costs the
    threads that hand messages over, beside the writer's own: `McapSink`'s ``writer_cpu_s``)."""
    def timed(self, *args, **kwargs):
        t0 = time.thread_time()
        try:
            return method(self, *args, **kwargs)
        finally:
            self.handover_cpu_s += time.thread_time() - t0
    timed.__name__, timed.__doc__ = method.__name__, method.__doc__
    return timed


def ns(t_s: float) -> int:
    return max(0, int(round(t_s * 1e9)))


def _dumps(obj: Any) -> bytes:
    return json.dumps(obj, separators=(",", ":"), allow_nan=True).encode()


def _finite(obj: Any) -> Any:
    """NaN and infinities as null: strict JSON, as Foxglove reads it."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _json_schema(title: str, properties: dict, required: tuple[str, ...] = ()) -> bytes:
    return _dumps({"title": title, "type": "object", "properties": properties, "required": list(required)})


ANY = {}
NUM = {"type": "number"}
STR = {"type": "string"}
INPUT_SCHEMA = _json_schema("fleetd.StationInput", {"args": {"type": "object"}}, ("args",))
EVENT_SCHEMA = _json_schema("fleetd.Event", {"seq": {"type": "integer"}, "stamp_s": NUM, "kind": STR, "level": STR,
                                             "summary": STR, "data": {"type": "object"}})
PLAN_SCHEMA = _json_schema("fleetd.Plan", {"stamp_s": NUM, "planner": STR, "goal": ANY, "error": ANY,
                                           "planning_ms": ANY, "count": {"type": "integer"}, "expansions": ANY,
                                           "waypoints": {"type": "array"}})
AUDIT_SCHEMA = _json_schema("fleetd.Audit", {"stamp_s": NUM, "user": ANY, "role": ANY, "method": STR, "path": STR,
                                             "body": ANY, "status": {"type": "integer"}, "answer": ANY})
PRESENCE_SCHEMA = _json_schema("fleetd.Presence", {"key": STR, "alive": {"type": "boolean"}})
DRONE_SCHEMA = _json_schema("fleetd.DroneTelemetry", {"stamp_s": NUM}, ("stamp_s",))
DRONE_COMMAND_SCHEMA = _json_schema("fleetd.DroneCommand", {"stamp_s": NUM, "command": STR, "args": {"type": "array"},
                                                            "error": ANY})


@lru_cache(maxsize=256)
def _spec(topic: str, title: str, schema: bytes, kind: str) -> ChannelSpec:
    """A JSON channel of fleetd's own, made once per topic."""
    return ChannelSpec(topic, title, "jsonschema", schema, "json", (("fleetd.kind", kind),))


@lru_cache(maxsize=1024)
def _fg_spec(topic: str, cls) -> ChannelSpec:
    """A Foxglove channel (its schema from `foxglove-sdk`), made once per topic."""
    s = cls.get_schema()
    return ChannelSpec(topic, s.name, s.encoding, bytes(s.data), "protobuf", (("fleetd.kind", "foxglove"),))


class StationRecorder:
    def __init__(self, cfg: StationConfig, epoch: int, version: str, runtime: str, path: Path | None = None,
                 extra: dict[str, str] | None = None, files: bool = True):
        """``runtime``: "bus" (fleetd) or "inprocess" (a headless run, which waits for the writer
        rather than drop anything); ``path``: one file there (no rotation) instead of the config's
        directory (`RecordingConfig`); ``extra``: more of the ``fleetd`` metadata (a scenario, its seed);
        ``files`` False: no files, only the live view (``recording.foxglove_port``)."""
        self.cfg = cfg
        self.rc = cfg.recording
        self.keys = FleetKeys(cfg.bus.fleet)
        self.session = secrets.token_hex(6)
        self.epoch, self.version, self.runtime = epoch, version, runtime
        self.extra = dict(extra or {})
        self.live = None
        if self.rc.foxglove_port is not None:
            from fleetd.recording.foxglove_live import FoxgloveLive

            self.live = FoxgloveLive(self.rc.foxglove_host, self.rc.foxglove_port)
        self.files = files
        self.sink = McapSink(self.rc.path(cfg.data_path()) if path is None else path.parent, cfg.station_id,
                             self._metadata, flush_s=self.rc.flush_s, queue_max=self.rc.queue, path=path,
                             blocking=runtime == "inprocess", files=files,
                             mirror=self.live.log if self.live is not None else None)
        self._seq = 0                      # the tape's order, across the session's files
        self.handover_cpu_s = 0.0          # CPU of the calls above on the callers' threads (`_timed`)
        self._bus_keys: dict[str, tuple | None] = {}
        # The wire bytes of the bus message this thread is handing the station now (`bus_tap`),
        # for the tape to record as they came (the same object: its bytes, not another's).
        self._wire = threading.local()
        self._taped_key = {"robot_state": self.keys.robot_state, "agent_info": self.keys.robot_info,
                           "scan": self.keys.robot_scan}
        self._taped_specs: dict[tuple[str, str], ChannelSpec | None] = {}
        self._declared: set[str] = set()           # topics the sink knows
        self._input_specs = {k: _spec(INPUT_PREFIX + k, "fleetd.StationInput", INPUT_SCHEMA, "input")
                             for k in INPUT_KINDS}
        self._events_seen = 0
        self._plan_count = -1
        self._due: dict[str, float] = {}   # channel -> next fleet time it is due (bounded rates)
        self._layer_version = -1
        self._drone_polys: object = None
        self._file_started: float | None = None     # fleet time the file in hand began
        self._mission_under_way = False
        self.missions = 0

    def _metadata(self, file_seq: int) -> dict[str, str]:
        return {"format": FORMAT, "session": self.session, "file_seq": str(file_seq), "runtime": self.runtime,
                "station_id": self.cfg.station_id, "version": self.version, "epoch": str(self.epoch),
                "clock": self.cfg.clock, "python": platform.python_version(), **self.extra,
                "config": self.cfg.model_dump_json()}

    # ---------------------------------------------------------------- helpers
    def _put(self, spec: ChannelSpec, t_s: float, payload, sequence: int = 0) -> None:
        topic = spec.topic
        if topic not in self._declared:
            self.sink.channel(spec)
            self._declared.add(topic)
        t_ns = int(round(t_s * 1e9))
        self.sink.put(topic, t_ns if t_ns > 0 else 0, payload, None, sequence)

    def due(self, name: str, t_s: float) -> bool:
        """Whether something recorded at ``pose_hz`` (ground truth, poses) is due again at ``t_s``."""
        return self._due_now(name, t_s, self.rc.pose_hz)

    def _due_now(self, name: str, t_s: float, hz: float) -> bool:
        if hz <= 0 or t_s < self._due.get(name, -math.inf):
            return False
        self._due[name] = t_s + 1.0 / hz
        return True

    # ---------------------------------------------------------------- inputs and the bus
    @_timed
    def tape(self, kind: str, now: float, args: tuple) -> None:
        """One station input, in order (the MCAP ``sequence``), at its time (``publish_time``, in
        whole ns as the `TapedStation` took it; ``log_time`` too, unless a clock reset put it back).
        Robot states, agents' builds and scans are the bus messages themselves, on their keys, in
        the bytes they came in; the rest go on ``/fleetd/input/<kind>`` as JSON."""
        self._seq += 1
        if kind in TAPED_ON_THE_BUS:
            msg, wire = args[0], self._wire
            payload = wire.payload if getattr(wire, "msg", None) is msg else None
            wire.msg = wire.payload = None
            if payload is not None or kind != "scan":
                spec = self._taped_spec(kind, msg.robot_id)
                if spec is not None:
                    self._put(spec, now, msg.model_dump_json if payload is None else payload, self._seq)
                    if kind == "scan":
                        self._scan_view(spec.topic, payload, now)
                    return
        if kind == "clock_reset":
            self.sink.rotate()          # a file's times never go back: the reset starts the next
        spec = self._input_specs[kind]
        self._put(spec, now, (lambda: _dumps({"args": encode_input(kind, args)})) if args else NO_ARGS, self._seq)

    def _taped_spec(self, kind: str, robot_id: str) -> ChannelSpec | None:
        spec = self._taped_specs.get((kind, robot_id), False)
        if spec is False:
            got = self._topic(self._taped_key[kind](robot_id))
            spec = None if got is None else got[1]
            if len(self._taped_specs) < 4096:
                self._taped_specs[(kind, robot_id)] = spec
        return spec

    def _bus_spec(self, key: str, topic: BusTopic) -> ChannelSpec:
        return ChannelSpec(key, f"fleetd.{topic.model.__name__}", "jsonschema", topic.schema_json,
                           topic.encoding, (("fleetd.kind", "bus"), ("fleetd.pattern", topic.pattern)))

    def _topic(self, key: str) -> tuple[BusTopic, ChannelSpec] | None:
        """The recorded kind and channel of a bus key (cached; a flood of forged keys is not)."""
        got = self._bus_keys.get(key, False)
        if got is False:
            topic = topic_of(self.keys, key)
            got = None if topic is None else (topic, self._bus_spec(key, topic))
            if len(self._bus_keys) < 4096:
                self._bus_keys[key] = got
        return got

    @_timed
    def bus_bytes(self, key: str, payload: bytes, now: float) -> None:
        """A bus message as it travelled (its wire bytes).  Robot states, builds and scans are
        left to the tape, which records each one the station takes, in its order."""
        self._bus_bytes(key, payload, now)

    def _bus_bytes(self, key: str, payload: bytes, now: float) -> None:
        got = self._topic(key)
        if got is not None and got[0].pattern not in TAPED_PATTERNS:
            self._put(got[1], now, payload)

    def bus_tap(self, clock: Callable[[], float]) -> Callable[[str, bytes, WireModel | None], None]:
        """`bus_bytes` as the bus's tap (`agents.transport.bus.Bus.tap`), for every message the
        station's session puts or decodes: a taped kind's bytes are kept for the tape (this
        thread hands the station that message next), the rest handed over at ``clock()`` (fleet s)."""
        wire, thread_time = self._wire, time.thread_time

        def tap(key: str, payload: bytes, msg: WireModel | None) -> None:
            t0 = thread_time()
            got = self._topic(key)
            if got is not None:
                if got[0].pattern not in TAPED_PATTERNS:
                    self._put(got[1], clock(), payload)
                elif msg is not None:
                    wire.msg, wire.payload = msg, payload
            self.handover_cpu_s += thread_time() - t0

        return tap

    @_timed
    def bus_message(self, key: str, msg: WireModel, now: float) -> None:
        """A wire message handed over as an object (the in-process runtime): encoded as on the bus."""
        got = self._topic(key)
        if got is None:
            return
        topic, spec = got
        self._put(spec, now, lambda: encode(msg))
        if topic.pattern == "robot/*/scan":
            self._scan_view(key, msg, now)

    def _scan_view(self, key: str, scan, now: float) -> None:
        """The scan in Foxglove's schema, in its robot's frame (decoded on the sink's thread)."""
        def make() -> bytes:
            if isinstance(scan, bytes):        # the wire layout read in place: no pydantic model
                (n,) = struct.unpack_from("<I", scan, 6)
                h = json.loads(scan[10:10 + n])
                ranges = np.frombuffer(scan, "<f4", offset=10 + n).tolist()
                return fx.laser_scan(h["stamp_s"], h["robot_id"], h["angle_min_rad"], h["angle_increment_rad"],
                                     ranges).encode()
            return fx.laser_scan(scan.stamp_s, scan.robot_id, scan.angle_min_rad, scan.angle_increment_rad,
                                 list(scan.ranges_m)).encode()

        rid = self.keys.robot_id_from(key)
        if rid:
            self._put(_fg_spec(fx.robot_scan_topic(rid), fx.fg.LaserScan), now, make)

    @_timed
    def presence(self, key: str, alive: bool, now: float) -> None:
        self._put(_spec("/fleetd/presence", "fleetd.Presence", PRESENCE_SCHEMA, "presence"), now,
                  _dumps({"key": key, "alive": alive}))

    # ---------------------------------------------------------------- decisions and the picture
    @_timed
    def after_step(self, station, now: float, drone_telemetry=None, drone_pose=None) -> None:
        """Once per station step, under the runtime's lock (cheap: values are copied, not encoded).
        ``drone_telemetry``: a function giving the link's `DroneTelemetry` (asked only when due;
        frozen, so encoded later); or ``drone_pose`` (x, y, z m, yaw rad)."""
        self._events(station, now)
        route = station.route
        if route.plan_info.count != self._plan_count:
            self._plan_count = route.plan_info.count
            p = route.plan_info
            plan = {"stamp_s": p.stamp_s, "planner": p.planner, "goal": p.goal, "error": p.error,
                    "planning_ms": p.planning_ms, "count": p.count, "expansions": p.expansions,
                    "waypoints": [list(w) for w in route.waypoints]}
            self._put(_spec("/fleetd/decisions/plan", "fleetd.Plan", PLAN_SCHEMA, "decision"), now,
                      lambda: _dumps(plan))
            leader = station.fleet.leader()
            start = leader.xy if leader is not None and leader.state is not None else None
            wps, goals = list(route.waypoints), list(station.mission.goals[station.mission.index:])
            self._put(_fg_spec(fx.TOPICS["route"], fx.fg.SceneUpdate), now,
                      lambda: fx.route_scene(now, start, wps, goals).encode())
        if self._due_now("pose", now, self.rc.pose_hz):
            frames = [(r.robot_id, r.state.pose.x_m, r.state.pose.y_m, 0.0, r.state.pose.yaw_rad)
                      for r in station.fleet.robots.values() if r.state is not None]
            t = drone_telemetry() if drone_telemetry is not None else None
            if drone_pose is not None:
                frames.append(("drone", *drone_pose))
            if t is not None and not math.isnan(t.x_m):
                frames.append(("drone", t.x_m, t.y_m, t.alt_m, t.yaw_rad))
                self._put(_spec("/fleetd/drone/telemetry", "fleetd.DroneTelemetry", DRONE_SCHEMA, "drone"), now,
                          lambda: _dumps(_finite({"stamp_s": now, **{k: v for k, v in t.__dict__.items() if k != "link"},
                                                  "link": t.link.value})))
            self._put(_fg_spec(fx.TOPICS["tf"], fx.fg.FrameTransforms), now,
                      lambda: fx.transforms(now, frames).encode())
        self._map_view(station, now)
        self._missions(station, now)

    def _events(self, station, now: float) -> None:
        new = station.events.after(self._events_seen)
        if not new:
            return
        self._events_seen = new[-1].seq
        ev_spec = _spec("/fleetd/events", "fleetd.Event", EVENT_SCHEMA, "event")
        log_spec = _fg_spec(fx.TOPICS["log"], fx.fg.Log)
        for logged in new:
            e = logged.event
            row = {"seq": logged.seq, "stamp_s": logged.stamp_s, "kind": e.kind, "level": e.level,
                   "summary": e.summary(), "data": e.data()}
            self._put(ev_spec, logged.stamp_s, lambda row=row: _dumps(row))
            self._put(log_spec, logged.stamp_s, lambda row=row: fx.log(row["stamp_s"], row["level"], row["kind"],
                                                                         row["summary"]).encode())

    def _map_view(self, station, now: float) -> None:
        polys = station._drone_obstacles
        if polys is not self._drone_polys:
            self._drone_polys = polys
            drone = [np.array(p) for p in polys]
            prior = [np.array(o.polygon_m) for o in self.cfg.map.obstacles]
            self._put(_fg_spec(fx.TOPICS["obstacles"], fx.fg.SceneUpdate), now,
                      lambda: fx.obstacles_scene(now, drone, prior).encode())
        layer = station.route.layer
        if layer is not None and layer.version != self._layer_version and self._due_now("occupancy", now, 0.5):
            self._layer_version = layer.version
            lidar = layer.lidar
            log_odds, drone_cells = lidar.l.copy(), layer.drone.copy()   # the rest on the writer's thread
            occ_t, free_t = logit(lidar.params.occupied_above), logit(lidar.params.free_below)
            res, x0, y0 = layer.res_m, layer.x0_m, layer.y0_m

            def make() -> bytes:
                cells = np.full(log_odds.shape, 50, np.uint8)
                cells[log_odds < free_t] = 0
                cells[(log_odds > occ_t) | (drone_cells > 0)] = 100
                return fx.occupancy_grid(now, cells, res, x0, y0).encode()

            self._put(_fg_spec(fx.TOPICS["occupancy"], fx.fg.Grid), now, make)

    def _missions(self, station, now: float) -> None:
        """A file per mission: the next opens when one ends; an idle station's after ``rotate_idle_s``."""
        under_way = station.coordinator.state.value != "initial"
        if self._file_started is None:
            self._file_started = now
        if under_way and not self._mission_under_way:
            self.missions += 1
        if self._mission_under_way and not under_way:
            self.sink.rotate()
            self._file_started = now
        elif not under_way and now - self._file_started >= self.rc.rotate_idle_s:
            self.sink.rotate()
            self._file_started = now
        self._mission_under_way = under_way

    # ---------------------------------------------------------------- from the map, the API, the drone
    @_timed
    def map_layers(self, layers, now: float) -> None:
        """The drone map's layers (`MapLayers`), when re-derived: the mosaic at ``mosaic_hz``."""
        if layers is None or not self._due_now("mosaic", now, self.rc.mosaic_hz):
            return
        image = layers.image.copy()

        def make() -> bytes:
            import cv2

            ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 80])
            return fx.compressed_image(now, "mosaic", buf.tobytes()).encode()

        self._put(_fg_spec(fx.TOPICS["mosaic"], fx.fg.CompressedImage), now, make)

    @_timed
    def camera_frame(self, key: str, payload: bytes | Callable[[], bytes], now: float) -> None:
        """A drone frame (its wire bytes, or a function making them): on its key and as an image,
        at ``camera_hz``."""
        if not self._due_now(f"camera:{key}", now, self.rc.camera_hz):
            return
        payload = payload() if callable(payload) else payload
        from agents.wire.codec import WireError
        from agents.wire.frame import unpack_frame

        try:
            unpack_frame(payload)          # a malformed frame is the frame source's to count, not recorded
        except WireError:
            return
        self._bus_bytes(key, payload, now)

        def make() -> bytes:
            from agents.wire.frame import unpack_frame

            header, jpeg = unpack_frame(payload)
            return fx.compressed_image(header.stamp_s, header.drone_id, jpeg).encode()

        drone = self.keys.robot_id_from(key) or key.split("/")[-2]
        self._put(_fg_spec(fx.camera_topic(drone), fx.fg.CompressedImage), now, make)

    @_timed
    def audit(self, now: float, user: str | None, role: str | None, method: str, path: str, body: Any,
              status: int, answer: Any) -> None:
        row = {"stamp_s": now, "user": user, "role": role, "method": method, "path": path, "body": body,
               "status": status, "answer": answer}
        self._put(_spec("/fleetd/audit", "fleetd.Audit", AUDIT_SCHEMA, "audit"), now, lambda: _dumps(row))

    @_timed
    def drone_command(self, now: float, command: str, args: tuple, error: str | None) -> None:
        row = {"stamp_s": now, "command": command, "args": [a if isinstance(a, (int, float, str, type(None)))
                                                             else repr(a) for a in args], "error": error}
        self._put(_spec("/fleetd/drone/commands", "fleetd.DroneCommand", DRONE_COMMAND_SCHEMA, "drone"), now,
                  lambda: _dumps(row))

    def status(self) -> dict:
        s = self.sink.status
        return {"enabled": self.files, "ok": s.ok, "path": s.path, "error": s.error, "files": s.files,
                "messages": s.messages, "bytes": s.bytes, "dropped": s.dropped, "session": self.session,
                "writer_cpu_s": round(s.writer_cpu_s, 3), "handover_cpu_s": round(self.handover_cpu_s, 3),
                "live_port": self.live.port if self.live is not None else None}

    def close(self) -> None:
        self.sink.close()
        if self.live is not None:
            self.live.close()


__all__ = ["INPUT_KINDS", "INPUT_PREFIX", "TAPED_ON_THE_BUS", "StationRecorder", "ns"]
