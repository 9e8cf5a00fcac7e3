"""`MavlinkDroneLink`: the station's `DroneLink` over MAVLink 2 (pymavlink), for ArduPilot vehicles.

A reader thread keeps the telemetry (in the local ENU frame, through the world's
`LocalFrame`), sends the station's GCS heartbeat at 1 Hz and supervises the vehicle's
heartbeat: CONNECTING until the first one, LOST after ``heartbeat_timeout_s`` without one,
CONNECTED again when it returns (``reconnects`` counts the returns).  Actions send a
COMMAND_LONG, wait for its COMMAND_ACK (retrying with the confirmation counter, as GCSes
do) and raise `CommandDenied` with the vehicle's STATUSTEXT reason, `CommandTimeout`, or
`LinkDown`.  It never arms or takes off by itself: only the calls below do.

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
from pathlib import Path

from agents.geometry.geodesy import LocalFrame, enu_yaw_to_heading, heading_to_enu_yaw
from fleetd.drone import (
    CommandDenied,
    CommandTimeout,
    DroneTelemetry,
    LinkDown,
    LinkState,
)
from fleetd.drone.mavlink_io import mav, mavutil

log = logging.getLogger(__name__)

COPTER_MODES = {"STABILIZE": 0, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9, "BRAKE": 17}
MODE_NAMES = {v: k for k, v in COPTER_MODES.items()}
RESULTS = {mav.MAV_RESULT_DENIED: "DENIED", mav.MAV_RESULT_FAILED: "FAILED",
           mav.MAV_RESULT_UNSUPPORTED: "UNSUPPORTED", mav.MAV_RESULT_TEMPORARILY_REJECTED: "TEMPORARILY_REJECTED"}


def load_signing_key(path: str | Path) -> bytes:
    """A signing key file: 32 raw bytes, or 64 hex characters."""
    data = Path(path).read_bytes()
    if len(data) == 32:
        return data
    text = data.decode(errors="replace").strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != 32:
        raise ValueError(f"{path}: a MAVLink signing key is 32 bytes (raw) or 64 hex characters")
    return key


class MavlinkDroneLink:
    def __init__(self, url: str, frame: LocalFrame, target_system: int = 1, heartbeat_timeout_s: float = 3.0,
                 ack_timeout_s: float = 1.5, retries: int = 3, signing_key: bytes | None = None,
                 source_system: int = 255, source_component: int = 190, gcs_heartbeat_hz: float = 1.0):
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
        self._cond = threading.Condition()
        # pymavlink connections are not thread-safe (a udpin link's client set changes as it reads):
        # every read and write of `conn` holds this lock; the reader waits on the socket outside it.
        self._io = threading.Lock()
        self._acks: dict[int, int] = {}
        self._texts: list[tuple[float, str]] = []
        self._last_vehicle_hb: float | None = None
        self._fields: dict = {"armed": False, "mode": "UNKNOWN", "x": math.nan, "y": math.nan, "alt": math.nan,
                              "vx": 0.0, "vy": 0.0, "vz": 0.0, "yaw": 0.0, "volt": math.nan, "pct": -1,
                              "landed": True, "home": None, "seq": 0, "stamp": 0.0}
        self._mission_requests: list = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="drone-link", daemon=True)
        self._thread.start()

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
        f = self._fields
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
                    self._cond.notify_all()
                f["armed"] = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
                f["mode"] = MODE_NAMES.get(msg.custom_mode, f"MODE_{msg.custom_mode}")
            elif kind == "GLOBAL_POSITION_INT":
                x, y, _ = self.frame.to_local(msg.lat / 1e7, msg.lon / 1e7, self.frame.alt_m)
                f.update(x=x, y=y, alt=msg.alt / 1000.0 - self.frame.alt_m, vx=msg.vy / 100.0, vy=msg.vx / 100.0,
                         vz=-msg.vz / 100.0, stamp=time.time())
                if msg.hdg != 65535:
                    f["yaw"] = heading_to_enu_yaw(math.radians(msg.hdg / 100.0))
            elif kind == "SYS_STATUS":
                f.update(volt=msg.voltage_battery / 1000.0, pct=msg.battery_remaining)
            elif kind == "EXTENDED_SYS_STATE":
                f["landed"] = msg.landed_state in (mav.MAV_LANDED_STATE_ON_GROUND, mav.MAV_LANDED_STATE_UNDEFINED)
            elif kind == "HOME_POSITION":
                hx, hy, hz = self.frame.to_local(msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0)
                f["home"] = (hx, hy, hz)
            elif kind == "MISSION_CURRENT":
                f["seq"] = msg.seq
            elif kind == "COMMAND_ACK":
                self._acks[msg.command] = msg.result
                self._cond.notify_all()
            elif kind == "STATUSTEXT":
                self._texts.append((now, msg.text))
                del self._texts[:-50]
                log.info("vehicle: %s", msg.text)
            elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"):
                self._mission_requests.append(msg)
                self._cond.notify_all()

    def telemetry(self) -> DroneTelemetry | None:
        with self._cond:
            f = self._fields
            if self.state is LinkState.CONNECTING:
                return None
            return DroneTelemetry(self.state, f["armed"], f["mode"], f["x"], f["y"], f["alt"], f["vx"], f["vy"],
                                  f["vz"], f["yaw"], f["volt"], f["pct"], f["landed"], f["home"], f["seq"],
                                  f["stamp"], self.reconnects)

    def wait_connected(self, timeout_s: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self.state is LinkState.CONNECTED, timeout_s)

    # ------------------------------------------------------------------ commands
    def _command(self, name: str, command: int, *params: float) -> None:
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        for confirmation in range(self.retries):
            with self._cond:
                if self.state is not LinkState.CONNECTED:
                    raise LinkDown(f"{name}: the drone link is {self.state.value}")
                self._acks.pop(command, None)
                sent_at = time.monotonic()
            self._send("command_long_send", self.target, 1, command, confirmation, *p)
            with self._cond:
                if self._cond.wait_for(lambda: command in self._acks, self.ack_timeout_s):
                    result = self._acks.pop(command)
                    if result in (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_IN_PROGRESS):
                        return
                    self._cond.wait(0.05)   # the reason's STATUSTEXT may trail the ACK
                    reason = next((t for at, t in reversed(self._texts) if at >= sent_at), "")
                    raise CommandDenied(name, RESULTS.get(result, str(result)), reason)
        raise CommandTimeout(f"{name}: no COMMAND_ACK after {self.retries} tries")

    def set_mode(self, mode: str) -> None:
        number = COPTER_MODES.get(mode.upper())
        if number is None:
            raise ValueError(f"unknown mode {mode!r}; known: {', '.join(COPTER_MODES)}")
        self._command(f"set mode {mode}", mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)

    def arm(self) -> None:
        self._command("arm", mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def disarm(self) -> None:
        self._command("disarm", mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)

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
        self._thread.join(timeout=2.0)
        with self._io:
            self.conn.close()
