"""`MavlinkDroneLink`: the station's `DroneLink` over MAVLink 2 (pymavlink), for ArduPilot vehicles.

A reader thread feeds every message to the `TelemetryBook` (local ENU frame through the
world's `LocalFrame`), sends the station's GCS heartbeat and supervises the vehicle's:
CONNECTING until the first one, LOST after ``heartbeat_timeout_s`` without one, CONNECTED
again when it returns (``reconnects`` counts the returns and the reboots it notices).
A second thread asks for the telemetry on every transition to connected: ArduCopter sends
nothing but its heartbeat unless asked, so each stream of ``streams`` is requested with
MAV_CMD_SET_MESSAGE_INTERVAL, HOME_POSITION with MAV_CMD_REQUEST_MESSAGE (until it comes,
and after each arming), FS_GCS_ENABLE is read; a stream that does not arrive is asked
for once more, then reported missing (`streams`).  Actions send a COMMAND_LONG, wait for
its COMMAND_ACK (retrying with the confirmation counter, as GCSes do) and raise
`CommandDenied` with the vehicle's STATUSTEXT reason (the relevant one: a warning or
worse, for that command), `CommandTimeout`, or `LinkDown`.  It never arms or takes off by
itself: only the calls below do.

The connection URL is pymavlink's: ``udpin:0.0.0.0:14550`` (listen, as a GCS does for
SITL or a MAVLink router), ``udpout:HOST:PORT``, ``tcp:HOST:PORT``, or a serial device
``/dev/ttyUSB0,57600`` (a telemetry radio).  Optional MAVLink 2 signing with a 32-byte key.
"""
from __future__ import annotations

import logging
import math
import select
import threading
import time

from agents.geometry.geodesy import LocalFrame, enu_yaw_to_heading
from fleetd.drone import (
    CommandDenied,
    CommandTimeout,
    DroneLinkError,
    DroneTelemetry,
    LinkDown,
    LinkState,
    StreamStatus,
)
from agents.drivers.mavlink_io import load_signing_key  # noqa: F401  (re-exported)
from fleetd.drone.mavlink_io import mav, mavutil
from fleetd.drone.streams import DEFAULT_STREAMS, OPTIONAL, StreamWatch, message_id
from fleetd.drone.telemetry_book import TelemetryBook

log = logging.getLogger(__name__)

COPTER_MODES = {"STABILIZE": 0, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9, "BRAKE": 17}
MODE_NAMES = {v: k for k, v in COPTER_MODES.items()}
RESULTS = {mav.MAV_RESULT_DENIED: "DENIED", mav.MAV_RESULT_FAILED: "FAILED",
           mav.MAV_RESULT_UNSUPPORTED: "UNSUPPORTED", mav.MAV_RESULT_TEMPORARILY_REJECTED: "TEMPORARILY_REJECTED"}
# Which of the vehicle's texts explain a refusal of which command (ArduPilot's wording).
REASON_PREFIXES = {mav.MAV_CMD_COMPONENT_ARM_DISARM: ("Arm", "PreArm", "Disarm"),
                   mav.MAV_CMD_DO_SET_MODE: ("Mode change", "Flight mode", "Auto:"),
                   mav.MAV_CMD_MISSION_START: ("Mode change", "Auto:", "Mission"),
                   mav.MAV_CMD_NAV_TAKEOFF: ("Takeoff",)}
HOME_ASK_PERIOD_S = 5.0
READ_PARAMS = ("FS_GCS_ENABLE",)


class MavlinkDroneLink:
    def __init__(self, url: str, frame: LocalFrame, target_system: int = 1, heartbeat_timeout_s: float = 3.0,
                 ack_timeout_s: float = 1.5, retries: int = 3, signing_key: bytes | None = None,
                 source_system: int = 255, source_component: int = 190, gcs_heartbeat_hz: float = 1.0,
                 streams: dict[str, float] | None = None, stale_after_s: float = 3.0, stream_grace_s: float = 3.0):
        self.frame = frame
        self.target = target_system
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.ack_timeout_s = ack_timeout_s
        self.retries = retries
        # MAVLink asks for >= 1 Hz; against a simulator running k times faster than real time, send k Hz
        # or its GCS failsafe (timed in simulated seconds) will trip.
        self.gcs_heartbeat_period_s = 1.0 / gcs_heartbeat_hz
        self.conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component,
                                               dialect="ardupilotmega", autoreconnect=True)
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=None)
        self.state = LinkState.CONNECTING
        self.reconnects = 0
        self.book = TelemetryBook(frame, stale_after_s)
        wanted = dict(DEFAULT_STREAMS if streams is None else streams)
        self._stream_ids = {name: message_id(name) for name in wanted}
        self.watch = StreamWatch(wanted, stream_grace_s)
        self.params: dict[str, float] = {}         # vehicle parameters read on connect (READ_PARAMS)
        self._cond = threading.Condition()
        # pymavlink connections are not thread-safe (a udpin link's client set changes as it reads):
        # every read and write of `conn` holds this lock; the reader waits on the socket outside it.
        self._io = threading.Lock()
        self._cmd_lock = threading.Lock()          # one command in flight at a time, as a GCS does
        self._acks: dict[int, int] = {}
        self._texts: list[tuple[float, int, str]] = []   # (station time, severity, text)
        self._last_vehicle_hb: float | None = None
        self._epoch = 0                            # +1 on every (re)connection or reboot: ask for streams again
        self._armed_epoch = 0                      # +1 on every arming: ask for HOME_POSITION again
        self._mission_requests: list = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="drone-link", daemon=True)
        self._thread.start()
        self._setup = threading.Thread(target=self._maintain, name="drone-link-streams", daemon=True)
        self._setup.start()

    # ------------------------------------------------------------------ reading
    def _run(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + self.gcs_heartbeat_period_s
                self._send("heartbeat_send", mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE)
            self._supervise(now)
            self._wait_readable(0.05)
            while True:
                try:
                    with self._io:
                        msg = self.conn.recv_match(blocking=False)
                except Exception as exc:   # a corrupt frame or a dropped serial port: keep reading
                    log.debug("drone link read failed: %s", exc)
                    break
                if msg is None:
                    break
                if msg.get_srcSystem() == self.target:
                    self._on_message(msg, time.monotonic())

    def _wait_readable(self, timeout_s: float) -> None:
        fd = getattr(self.conn, "fd", None)
        if fd is None:
            self._stop.wait(timeout_s)
            return
        try:
            select.select([fd], [], [], timeout_s)
        except (OSError, ValueError):
            self._stop.wait(timeout_s)

    def _send(self, method: str, *args) -> None:
        """Call ``conn.mav.<method>(*args)`` under the I/O lock; a send that fails (no route, port gone) is logged."""
        try:
            with self._io:
                getattr(self.conn.mav, method)(*args)
        except OSError as exc:
            log.debug("drone link send failed: %s", exc)

    def _supervise(self, now: float) -> None:
        with self._cond:
            if self.state is LinkState.CONNECTED and self._last_vehicle_hb is not None \
                    and now - self._last_vehicle_hb > self.heartbeat_timeout_s:
                self.state = LinkState.LOST
                log.warning("drone link lost (no heartbeat for %.1f s)", self.heartbeat_timeout_s)
                self._cond.notify_all()

    def _on_message(self, msg, now: float) -> None:
        kind = msg.get_type()
        with self._cond:
            if kind == "HEARTBEAT":
                if msg.type == mav.MAV_TYPE_GCS:
                    return
                self._last_vehicle_hb = now
                if self.state is not LinkState.CONNECTED:
                    if self.state is LinkState.LOST:
                        self.reconnects += 1
                        log.info("drone link reconnected")
                    else:
                        log.info("drone link connected")
                    self.state = LinkState.CONNECTED
                    self.book.reset()                 # nothing from before the loss passes for new
                    self._new_epoch()
                was_armed = self.book.armed
                self.book.update(msg, now)
                self.book.mode = MODE_NAMES.get(msg.custom_mode, f"MODE_{msg.custom_mode}")
                if self.book.armed and not was_armed:
                    self._armed_epoch += 1
                self._cond.notify_all()
            elif kind == "COMMAND_ACK":
                self._acks[msg.command] = msg.result
                self._cond.notify_all()
            elif kind == "STATUSTEXT":
                self._texts.append((now, msg.severity, msg.text))
                del self._texts[:-50]
                log.info("vehicle: %s", msg.text)
            elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"):
                self._mission_requests.append(msg)
                self._cond.notify_all()
            elif kind == "PARAM_VALUE":
                self.params[msg.param_id] = msg.param_value
            else:
                if self.book.update(msg, now) and self.state is LinkState.CONNECTED:
                    self.reconnects += 1
                    log.warning("the vehicle rebooted (its time since boot went back): asking for its streams again")
                    self._new_epoch()
                self.watch.seen(kind, now)

    def _new_epoch(self) -> None:
        self._epoch += 1
        self.watch.restart()
        self._cond.notify_all()

    def telemetry(self) -> DroneTelemetry | None:
        with self._cond:
            if self.state is LinkState.CONNECTING:
                return None
            return self.book.snapshot(time.monotonic(), self.state, self.reconnects, wall_s=time.time())

    def streams(self) -> list[StreamStatus]:
        with self._cond:
            return self.watch.status(time.monotonic())

    def vehicle_text(self, since_s: float = 0.0, prefixes: tuple[str, ...] = ()) -> str:
        """The vehicle's most telling STATUSTEXT since ``since_s`` (station monotonic s): a warning
        or worse starting with one of ``prefixes``, else any warning or worse, else ""."""
        with self._cond:
            recent = [(sev, text) for at, sev, text in self._texts if at >= since_s]
        bad = [text for sev, text in recent if sev <= mav.MAV_SEVERITY_WARNING]
        for text in reversed(bad):
            if not prefixes or text.startswith(prefixes):
                return text
        return bad[-1] if bad else ""

    def wait_connected(self, timeout_s: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self.state is LinkState.CONNECTED, timeout_s)

    # ------------------------------------------------------------------ asking for telemetry
    def _maintain(self) -> None:
        """On each new connection: ask for every stream, HOME_POSITION and the parameters; then keep watching."""
        done_epoch = done_armed = 0
        next_home = 0.0
        while not self._stop.wait(0.2):
            with self._cond:
                if self.state is not LinkState.CONNECTED:
                    continue
                epoch, armed_epoch = self._epoch, self._armed_epoch
                has_home = self.book.snapshot(time.monotonic(), self.state, 0).home is not None
            try:
                now = time.monotonic()
                if epoch != done_epoch:
                    self._ask_streams(list(self.watch.wanted), now)
                    self._read_params()
                    done_epoch, next_home = epoch, 0.0
                if armed_epoch != done_armed:     # ArduCopter moves home to where it armed
                    done_armed, next_home = armed_epoch, 0.0
                if (not has_home or next_home == 0.0) and now >= next_home:
                    next_home = now + HOME_ASK_PERIOD_S
                    if any(name not in self.params for name in READ_PARAMS):
                        self._read_params()       # PARAM_VALUE has no ACK: asked again until it comes
                    self.request_message(mav.MAVLINK_MSG_ID_HOME_POSITION)
                with self._cond:
                    again, missing = self.watch.check(time.monotonic())
                if again:
                    self._ask_streams(again, time.monotonic())
                for name in missing:
                    log.warning("the vehicle does not send %s although it accepted %.1f Hz", name,
                                self.watch.wanted[name])
            except LinkDown:
                done_epoch = -1                   # asked again once the link is back
            except DroneLinkError as exc:         # e.g. HOME_POSITION refused: the streams still stand
                log.info("drone link: asking for telemetry: %s", exc)

    def _ask_streams(self, names: list[str], now: float) -> None:
        for name in names:
            hz = self.watch.wanted[name]
            try:
                self._command(f"stream {name}", mav.MAV_CMD_SET_MESSAGE_INTERVAL, self._stream_ids[name], 1e6 / hz)
                result = "accepted"
            except CommandDenied as exc:
                result = "unsupported" if exc.result == "UNSUPPORTED" else "refused"
                level = logging.INFO if name in OPTIONAL else logging.WARNING
                log.log(level, "the vehicle refused %s at %.1f Hz: %s", name, hz, exc)
            except CommandTimeout:
                result = "no_answer"
            with self._cond:
                self.watch.asked(name, result, now)

    def _read_params(self) -> None:
        for name in READ_PARAMS:
            self._send("param_request_read_send", self.target, 1, name.encode(), -1)

    def request_message(self, message_id_: int) -> None:
        """MAV_CMD_REQUEST_MESSAGE: the vehicle sends that message once (if it has it)."""
        self._command("request message", mav.MAV_CMD_REQUEST_MESSAGE, message_id_)

    # ------------------------------------------------------------------ commands
    def _command(self, name: str, command: int, *params: float, frame: int | None = None) -> None:
        """COMMAND_LONG, or COMMAND_INT in ``frame`` (params 5 and 6 then go as degE7 integers: a
        position in COMMAND_LONG's float32 degrees is ~0.3 m coarse)."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        with self._cmd_lock:
            sent_at = time.monotonic()
            for confirmation in range(self.retries):
                with self._cond:
                    if self.state is not LinkState.CONNECTED:
                        raise LinkDown(f"{name}: the drone link is {self.state.value}")
                    self._acks.pop(command, None)
                if frame is None:
                    self._send("command_long_send", self.target, 1, command, confirmation, *p)
                else:
                    self._send("command_int_send", self.target, 1, frame, command, 0, 0, *p[:4],
                               int(round(p[4] * 1e7)), int(round(p[5] * 1e7)), p[6])
                with self._cond:
                    if self._cond.wait_for(lambda: command in self._acks or self._stop.is_set(), self.ack_timeout_s):
                        if self._stop.is_set():
                            raise LinkDown(f"{name}: the drone link is closed")
                        result = self._acks.pop(command)
                        if result in (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_IN_PROGRESS):
                            return
                        self._cond.wait(0.1)   # the reason's STATUSTEXT may trail the ACK
                        break
            else:
                raise CommandTimeout(f"{name}: no COMMAND_ACK after {self.retries} tries")
        reason = self.vehicle_text(sent_at, REASON_PREFIXES.get(command, ()))
        raise CommandDenied(name, RESULTS.get(result, str(result)), reason)

    def set_mode(self, mode: str) -> None:
        number = COPTER_MODES.get(mode.upper())
        if number is None:
            raise ValueError(f"unknown mode {mode!r}; known: {', '.join(COPTER_MODES)}")
        self._command(f"set mode {mode}", mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)

    def arm(self) -> None:
        self._command("arm", mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def disarm(self) -> None:
        self._command("disarm", mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)

    def mission_start(self) -> None:
        """MAV_CMD_MISSION_START: fly the uploaded mission (ArduCopter needs it to start AUTO on the ground)."""
        self._command("mission start", mav.MAV_CMD_MISSION_START, 0, 0)

    def set_home(self, x_m: float, y_m: float) -> None:
        """MAV_CMD_DO_SET_HOME at (x_m, y_m) on the ground (the local frame's origin altitude)."""
        lat, lon, _ = self.frame.to_geodetic(x_m, y_m, 0.0)
        self._command("set home", mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat, lon, self.frame.alt_m,
                      frame=mav.MAV_FRAME_GLOBAL)
        self.request_message(mav.MAVLINK_MSG_ID_HOME_POSITION)

    def takeoff(self, alt_m: float) -> None:
        """Take off to ``alt_m`` above home (the vehicle must be armed and in GUIDED)."""
        self._command("takeoff", mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, alt_m)

    def land(self) -> None:
        self._command("land", mav.MAV_CMD_NAV_LAND)

    def rtl(self) -> None:
        self._command("return to launch", mav.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    def change_speed(self, speed_mps: float) -> None:
        self._command("change speed", mav.MAV_CMD_DO_CHANGE_SPEED, 1, speed_mps, -1)

    def goto(self, x_m: float, y_m: float, alt_m: float, yaw_rad: float | None = None) -> None:
        """A GUIDED position setpoint (SET_POSITION_TARGET_GLOBAL_INT, no ACK in MAVLink)."""
        with self._cond:
            if self.state is not LinkState.CONNECTED:
                raise LinkDown(f"goto: the drone link is {self.state.value}")
        lat, lon, _ = self.frame.to_geodetic(x_m, y_m, 0.0)
        mask = 0b0000_1111_1111_1000 if yaw_rad is None else 0b0000_1011_1111_1000   # position (+ yaw)
        yaw = enu_yaw_to_heading(yaw_rad) if yaw_rad is not None else 0.0
        if yaw > math.pi:
            yaw -= 2 * math.pi
        self._send("set_position_target_global_int_send", 0, self.target, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                   mask, int(round(lat * 1e7)), int(round(lon * 1e7)), alt_m, 0, 0, 0, 0, 0, 0, yaw, 0)

    def upload_mission(self, waypoints: list[tuple[float, float, float]], takeoff_alt_m: float | None = None,
                       end: str = "rtl", timeout_s: float = 10.0) -> None:
        """Upload a mission: optional takeoff, the waypoints (x, y, alt above home), then RTL or LAND."""
        items = [(mav.MAV_CMD_NAV_WAYPOINT, 0, 0, 0.0)]   # item 0: home, as ArduPilot numbers it
        if takeoff_alt_m is not None:
            items.append((mav.MAV_CMD_NAV_TAKEOFF, 0, 0, takeoff_alt_m))
        for x, y, alt in waypoints:
            lat, lon, _ = self.frame.to_geodetic(x, y, 0.0)
            items.append((mav.MAV_CMD_NAV_WAYPOINT, int(round(lat * 1e7)), int(round(lon * 1e7)), alt))
        items.append((mav.MAV_CMD_NAV_RETURN_TO_LAUNCH if end == "rtl" else mav.MAV_CMD_NAV_LAND, 0, 0, 0.0))
        with self._cond:
            if self.state is not LinkState.CONNECTED:
                raise LinkDown("mission upload: the drone link is down")
            self._mission_requests.clear()
        self._send("mission_count_send", self.target, 1, len(items), mav.MAV_MISSION_TYPE_MISSION)
        deadline = time.monotonic() + timeout_s
        while True:
            with self._cond:
                if not self._cond.wait_for(lambda: self._mission_requests, max(0.0, deadline - time.monotonic())):
                    raise CommandTimeout("mission upload: the vehicle stopped asking for items")
                msg = self._mission_requests.pop(0)
            if msg.get_type() == "MISSION_ACK":
                if msg.type != mav.MAV_MISSION_ACCEPTED:
                    raise CommandDenied("mission upload", f"MISSION_ACK {msg.type}")
                return
            cmd, lat, lon, alt = items[msg.seq]
            self._send("mission_item_int_send", self.target, 1, msg.seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd,
                       0, 1, 0, 0, 0, 0, lat, lon, alt, mav.MAV_MISSION_TYPE_MISSION)

    def close(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self._thread.join(timeout=2.0)
        self._setup.join(timeout=2.0 + self.ack_timeout_s * self.retries)
        with self._io:
            self.conn.close()
