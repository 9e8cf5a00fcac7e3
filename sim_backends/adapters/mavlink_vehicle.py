"""`MavlinkVehicle`: the simulated drone's MAVLink 2 face, speaking like an ArduCopter vehicle.

Like ArduCopter with no MAVn_* stream parameters set, it sends only HEARTBEAT until a GCS
asks: MAV_CMD_SET_MESSAGE_INTERVAL per message, or REQUEST_DATA_STREAM per ArduPilot stream
group (`STREAM_GROUPS`; EXTENDED_SYS_STATE and HOME_POSITION are in none).  HOME_POSITION
goes out on MAV_CMD_REQUEST_MESSAGE and whenever home changes.  It answers
REQUEST_MESSAGE, acknowledges every COMMAND_LONG / COMMAND_INT (ACCEPTED, DENIED with a
STATUSTEXT giving the reason, or UNSUPPORTED), takes GUIDED position targets, runs the
mission protocol (upload, download, clear, set current) and the parameter protocol, and
watches GCS heartbeats for the failsafe.  Malformed or foreign messages are counted and
ignored.  The vehicle's time (``time_boot_ms``) is the simulation time it is stepped with.
"""
from __future__ import annotations

import logging
import math

from agents.geometry.geodesy import LocalFrame, heading_to_enu_yaw
from fleetd.drone.mavlink_io import mav, mavutil
from sim_backends.world.autopilot import (
    FORCE_DISARM_MAGIC,
    Autopilot,
    CommandDenied,
    ItemKind,
    MissionItem,
    Mode,
)
from sim_backends.adapters.mavlink_poll import drain
from sim_backends.adapters.mavlink_telemetry import Telemetry

log = logging.getLogger(__name__)

# Stream rates (Hz) of a vehicle no GCS has configured: ArduCopter 4.7 over a MAVLink port
# whose MAVn_* rates are unset sends its heartbeat and nothing else.
DEFAULT_RATES = {mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0}
# ArduPilot's stream groups (GCS_MAVLink's ``all_stream_entries``), for REQUEST_DATA_STREAM.
STREAM_GROUPS = {
    mav.MAV_DATA_STREAM_EXTENDED_STATUS: (mav.MAVLINK_MSG_ID_SYS_STATUS, mav.MAVLINK_MSG_ID_GPS_RAW_INT,
                                          mav.MAVLINK_MSG_ID_MISSION_CURRENT),
    mav.MAV_DATA_STREAM_POSITION: (mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
    mav.MAV_DATA_STREAM_EXTRA1: (mav.MAVLINK_MSG_ID_ATTITUDE,),
    mav.MAV_DATA_STREAM_EXTRA3: (mav.MAVLINK_MSG_ID_BATTERY_STATUS, mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT),
}
NAV_ITEMS = {
    mav.MAV_CMD_NAV_WAYPOINT: ItemKind.WAYPOINT, mav.MAV_CMD_NAV_TAKEOFF: ItemKind.TAKEOFF,
    mav.MAV_CMD_NAV_LAND: ItemKind.LAND, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: ItemKind.RTL,
    mav.MAV_CMD_DO_CHANGE_SPEED: ItemKind.CHANGE_SPEED,
}
ITEM_RETRY_S = 1.0
ITEM_RETRIES = 5


class MavlinkVehicle:
    def __init__(self, autopilot: Autopilot, frame: LocalFrame, url: str, signing_key: bytes | None = None,
                 withhold: tuple[str, ...] = ()):
        self.ap = autopilot
        self.frame = frame
        self.telemetry = Telemetry(autopilot, frame)
        self.sysid = autopilot.spec.system_id
        self.conn = mavutil.mavlink_connection(url, source_system=self.sysid, source_component=1,
                                               dialect="ardupilotmega")
        self.conn.mav.robust_parsing = True
        if signing_key is not None:   # sign everything; accept only frames signed with this key
            self.conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=None)
        self.rates = dict(DEFAULT_RATES)
        self._next_due = {mid: 0.0 for mid in self.rates}
        self.bad_messages = 0
        # Messages it accepts to stream but never sends: a firmware fault, for tests of a GCS's checks.
        self.withhold = {getattr(mav, f"MAVLINK_MSG_ID_{name}") for name in withhold}
        self._upload: dict | None = None     # mission upload in progress
        self._raw_mission: list = []         # the items as uploaded (home first), for download
        self._boot_ms = 0
        t = self.telemetry
        self._builders = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: t.heartbeat,
            mav.MAVLINK_MSG_ID_SYS_STATUS: t.sys_status,
            mav.MAVLINK_MSG_ID_GPS_RAW_INT: lambda: t.gps_raw_int(self._boot_ms),
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: lambda: t.global_position_int(self._boot_ms),
            mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: lambda: t.local_position_ned(self._boot_ms),
            mav.MAVLINK_MSG_ID_ATTITUDE: lambda: t.attitude(self._boot_ms),
            mav.MAVLINK_MSG_ID_HOME_POSITION: t.home_position,
            mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: t.extended_sys_state,
            mav.MAVLINK_MSG_ID_BATTERY_STATUS: t.battery_status,
            mav.MAVLINK_MSG_ID_MISSION_CURRENT: t.mission_current,
            mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT: t.ekf_status_report,
            mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: t.autopilot_version,
        }

    # ------------------------------------------------------------------ I/O
    def send(self, msg) -> None:
        try:
            self.conn.mav.send(msg)
        except OSError as exc:   # no peer yet on a udpin link, or the network is down
            log.debug("send failed: %s", exc)

    def poll(self, now: float) -> None:
        """Handle every message waiting on the link."""
        self._boot_ms = int(now * 1000)
        self.bad_messages += drain(self.conn, lambda msg: self.handle(msg, now))
        self._upload_timeouts(now)

    def publish(self, now: float, events) -> None:
        """Send the streams that are due, the autopilot's texts and reached mission items."""
        self._boot_ms = int(now * 1000)
        for severity, text in events.texts:
            self.statustext(severity, text)
        for index in events.reached:
            self.send(mav.MAVLink_mission_item_reached_message(index + 1))
        if events.home_changed and (home := self._build(mav.MAVLINK_MSG_ID_HOME_POSITION)) is not None:
            self.send(home)
        for mid, rate in self.rates.items():
            if rate <= 0 or now < self._next_due[mid] or mid in self.withhold:
                continue
            self._next_due[mid] = max(self._next_due[mid] + 1.0 / rate, now)
            msg = self._build(mid)
            if msg is not None:
                self.send(msg)

    def statustext(self, severity: int, text: str) -> None:
        self.send(mav.MAVLink_statustext_message(severity, text[:50].encode()))

    def _build(self, mid: int):
        build = self._builders.get(mid)
        return build() if build else None

    # ------------------------------------------------------------------ dispatch
    def _for_us(self, msg) -> bool:
        target = getattr(msg, "target_system", 0)
        return target in (0, self.sysid)

    def handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.type == mav.MAV_TYPE_GCS:
                self.ap.gcs_heartbeat(now)
            return
        if not self._for_us(msg):
            return
        handler = {
            "COMMAND_LONG": self._on_command_long, "COMMAND_INT": self._on_command_int,
            "SET_POSITION_TARGET_LOCAL_NED": self._on_target_local, "SET_POSITION_TARGET_GLOBAL_INT": self._on_target_global,
            "MISSION_COUNT": self._on_mission_count, "MISSION_ITEM_INT": self._on_mission_item,
            "MISSION_ITEM": self._on_mission_item, "MISSION_REQUEST_LIST": self._on_mission_request_list,
            "MISSION_REQUEST_INT": self._on_mission_request, "MISSION_REQUEST": self._on_mission_request,
            "MISSION_CLEAR_ALL": self._on_mission_clear, "MISSION_SET_CURRENT": self._on_mission_set_current,
            "MISSION_ACK": lambda m, n: None,
            "PARAM_REQUEST_LIST": self._on_param_list, "PARAM_REQUEST_READ": self._on_param_read,
            "PARAM_SET": self._on_param_set, "SET_MODE": self._on_set_mode,
            "REQUEST_DATA_STREAM": self._on_request_data_stream,
        }.get(kind)
        if handler is not None:
            handler(msg, now)

    def _ack(self, command: int, result: int, msg=None) -> None:
        src_sys = msg.get_srcSystem() if msg is not None else 0
        src_comp = msg.get_srcComponent() if msg is not None else 0
        self.send(mav.MAVLink_command_ack_message(command, result, 0, 0, src_sys, src_comp))

    def _on_command_long(self, msg, now: float) -> None:
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._command(msg.command, p, None, now, msg)

    def _on_command_int(self, msg, now: float) -> None:
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
        self._command(msg.command, p, msg.frame, now, msg)

    def _command(self, command: int, p: tuple, frame: int | None, now: float, msg) -> None:
        ap = self.ap
        try:
            if any(isinstance(v, float) and math.isnan(v) for v in p[:4]) and command in (
                    mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_DO_CHANGE_SPEED):
                raise CommandDenied(f"command {command}: NaN parameter")
            if command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
                if p[0] == 1:
                    ap.arm(now)
                elif p[0] == 0:
                    ap.disarm(force=int(p[1]) == FORCE_DISARM_MAGIC)
                else:
                    raise CommandDenied(f"Arm/disarm: param1 {p[0]:g} must be 0 or 1")
            elif command == mav.MAV_CMD_DO_SET_MODE:
                if not int(p[0]) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                    raise CommandDenied("Set mode: only custom modes (base mode flag 1) are supported")
                ap.set_mode(int(p[1]))
            elif command == mav.MAV_CMD_NAV_TAKEOFF:
                ap.takeoff(float(p[6]))
            elif command == mav.MAV_CMD_NAV_LAND:
                ap.land()
            elif command == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                ap.rtl()
            elif command == mav.MAV_CMD_DO_REPOSITION:
                x, y, z = self._command_position(p, frame)
                if p[0] > 0:
                    ap.change_speed(float(p[0]))
                ap.goto(x, y, z, None if math.isnan(p[3]) else heading_to_enu_yaw(math.radians(p[3])))
            elif command == mav.MAV_CMD_DO_CHANGE_SPEED:
                ap.change_speed(float(p[1]))
            elif command == mav.MAV_CMD_MISSION_START:
                ap.mission_start()
            elif command == mav.MAV_CMD_DO_SET_HOME:
                if int(p[0]) == 1:
                    s = ap.state
                    ap.set_home(s.x, s.y, 0.0)
                else:
                    ap.set_home(*self._command_position(p, frame, relative_default=False))
            elif command == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
                self._set_interval(int(p[0]), float(p[1]))
            elif command == mav.MAV_CMD_REQUEST_MESSAGE:
                if int(p[0]) not in self._builders:
                    raise CommandDenied(f"Request message: message {int(p[0])} not available")
                built = self._build(int(p[0]))
                self._ack(command, mav.MAV_RESULT_ACCEPTED, msg)
                if built is not None:   # e.g. no HOME_POSITION before there is a home: accepted, nothing sent
                    self.send(built)
                return
            elif command == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                self._ack(command, mav.MAV_RESULT_ACCEPTED, msg)
                self.send(self.telemetry.autopilot_version())
                return
            else:
                self._ack(command, mav.MAV_RESULT_UNSUPPORTED, msg)
                return
        except CommandDenied as exc:
            self.statustext(exc.severity, str(exc))
            self._ack(command, mav.MAV_RESULT_DENIED, msg)
            return
        self._ack(command, mav.MAV_RESULT_ACCEPTED, msg)

    def _command_position(self, p: tuple, frame: int | None, relative_default: bool = True) -> tuple[float, float, float]:
        """A command's lat/lon/alt (COMMAND_INT: degE7 in ``frame``; COMMAND_LONG: degrees, altitude
        relative to home for DO_REPOSITION, above mean sea level for DO_SET_HOME) -> local ENU."""
        lat, lon = (p[4] / 1e7, p[5] / 1e7) if frame is not None else (p[4], p[5])
        relative = frame in (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) or (
            frame is None and relative_default)
        if not (-90 <= lat <= 90 and -180 <= lon <= 180) or math.isnan(p[6]) or (lat == 0 and lon == 0):
            raise CommandDenied(f"Location ({lat}, {lon}, {p[6]}) is not a position")
        return self._to_local(lat, lon, float(p[6]), relative)

    def _to_local(self, lat: float, lon: float, alt: float, relative: bool) -> tuple[float, float, float]:
        x, y, _ = self.frame.to_local(lat, lon, self.frame.alt_m)
        z = alt if relative else alt - self.frame.alt_m
        return x, y, z

    def _set_interval(self, mid: int, interval_us: float) -> None:
        if mid not in self._builders:
            raise CommandDenied(f"Set message interval: message {mid} not streamed")
        if interval_us == -1:
            self.rates[mid] = 0.0
        elif interval_us == 0:
            self.rates[mid] = DEFAULT_RATES.get(mid, 0.0)
        elif interval_us < 0 or interval_us < 1000:
            raise CommandDenied(f"Set message interval: {interval_us:g} us out of range (>= 1000, 0 or -1)")
        else:
            self.rates[mid] = 1e6 / interval_us
        self._next_due.setdefault(mid, 0.0)

    def _on_request_data_stream(self, msg, now: float) -> None:
        """REQUEST_DATA_STREAM: a stream group (or all) on at ``req_message_rate`` Hz, or off."""
        groups = STREAM_GROUPS.keys() if msg.req_stream_id == mav.MAV_DATA_STREAM_ALL else (
            [msg.req_stream_id] if msg.req_stream_id in STREAM_GROUPS else [])
        rate = float(msg.req_message_rate) if msg.start_stop else 0.0
        for group in groups:
            for mid in STREAM_GROUPS[group]:
                self.rates[mid] = rate
                self._next_due.setdefault(mid, 0.0)

    def _on_set_mode(self, msg, now: float) -> None:
        try:
            self.ap.set_mode(int(msg.custom_mode))
        except CommandDenied as exc:
            self.statustext(exc.severity, str(exc))

    # ------------------------------------------------------------------ guided targets
    def _on_target_local(self, msg, now: float) -> None:
        if msg.coordinate_frame not in (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED):
            self.statustext(mav.MAV_SEVERITY_WARNING, f"Target frame {msg.coordinate_frame} not supported")
            return
        if msg.type_mask & 0b111:   # position ignored: velocity targets are not supported here
            self.statustext(mav.MAV_SEVERITY_WARNING, "Only position targets are supported")
            return
        x, y, z = msg.y, msg.x, -msg.z   # NED -> ENU
        if msg.coordinate_frame == mav.MAV_FRAME_LOCAL_OFFSET_NED:
            s = self.ap.state
            x, y, z = s.x + x, s.y + y, s.z + z
        self._guided(x, y, z, msg)

    def _on_target_global(self, msg, now: float) -> None:
        if msg.type_mask & 0b111:
            self.statustext(mav.MAV_SEVERITY_WARNING, "Only position targets are supported")
            return
        relative = msg.coordinate_frame in (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT)
        x, y, z = self._to_local(msg.lat_int / 1e7, msg.lon_int / 1e7, msg.alt, relative)
        self._guided(x, y, z, msg)

    def _guided(self, x: float, y: float, z: float, msg) -> None:
        if not all(math.isfinite(v) for v in (x, y, z)):
            self.statustext(mav.MAV_SEVERITY_WARNING, "Guided target is not finite")
            return
        yaw = None if msg.type_mask & (1 << 10) else heading_to_enu_yaw(msg.yaw)
        if self.ap.mode is not Mode.GUIDED:
            return   # like ArduCopter: position targets are only for GUIDED
        try:
            self.ap.goto(x, y, z, yaw)
        except CommandDenied as exc:   # ArduCopter drops a target it cannot fly without a word
            log.debug("guided target dropped: %s", exc)

    # ------------------------------------------------------------------ mission protocol
    def _on_mission_count(self, msg, now: float) -> None:
        if getattr(msg, "mission_type", 0) != mav.MAV_MISSION_TYPE_MISSION:
            self._mission_ack(msg, mav.MAV_MISSION_UNSUPPORTED, getattr(msg, "mission_type", 0))
            return
        if msg.count == 0:
            self._finish_upload(msg, [])
            return
        if msg.count > 500:
            self._mission_ack(msg, mav.MAV_MISSION_NO_SPACE)
            return
        self._upload = {"count": msg.count, "items": {}, "next": 0, "asked_at": now, "tries": 0,
                        "peer": (msg.get_srcSystem(), msg.get_srcComponent())}
        self._request_item(0, now)

    def _request_item(self, seq: int, now: float) -> None:
        up = self._upload
        up["next"], up["asked_at"] = seq, now
        self.send(mav.MAVLink_mission_request_int_message(up["peer"][0], up["peer"][1], seq,
                                                          mav.MAV_MISSION_TYPE_MISSION))

    def _upload_timeouts(self, now: float) -> None:
        up = self._upload
        if up is None or now - up["asked_at"] < ITEM_RETRY_S:
            return
        up["tries"] += 1
        if up["tries"] > ITEM_RETRIES:
            self._upload = None
            self.statustext(mav.MAV_SEVERITY_WARNING, "Mission upload timed out")
            return
        self._request_item(up["next"], now)

    def _on_mission_item(self, msg, now: float) -> None:
        up = self._upload
        if up is None or msg.seq != up["next"]:
            return   # not uploading, or a duplicate: the next request goes out on time
        up["items"][msg.seq] = msg
        up["tries"] = 0
        if msg.seq + 1 < up["count"]:
            self._request_item(msg.seq + 1, now)
            return
        items = [up["items"][i] for i in range(up["count"])]
        self._upload = None
        self._finish_upload(msg, items)

    def _finish_upload(self, msg, raw_items: list) -> None:
        try:
            # Item 0 is the home position, as in ArduPilot; the mission is the rest.
            items = [self._mission_item(m) for m in raw_items[1:]]
            self.ap.set_mission(items)
        except CommandDenied as exc:
            self.statustext(mav.MAV_SEVERITY_WARNING, str(exc))
            self._mission_ack(msg, mav.MAV_MISSION_DENIED)
            return
        except ValueError as exc:
            self.statustext(mav.MAV_SEVERITY_WARNING, str(exc)[:50])
            self._mission_ack(msg, mav.MAV_MISSION_UNSUPPORTED)
            return
        self._raw_mission = raw_items
        self._mission_ack(msg, mav.MAV_MISSION_ACCEPTED)

    def _mission_item(self, m) -> MissionItem:
        kind = NAV_ITEMS.get(m.command)
        if kind is None:
            raise ValueError(f"mission command {m.command} unsupported")
        if kind is ItemKind.CHANGE_SPEED:
            return MissionItem(kind, speed=float(m.param2))
        if kind is ItemKind.RTL:
            return MissionItem(kind)
        is_int = m.get_type() == "MISSION_ITEM_INT"
        lat, lon = (m.x / 1e7, m.y / 1e7) if is_int else (m.x, m.y)
        relative = m.frame in (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
        if m.frame not in (mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                           mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            raise ValueError(f"mission frame {m.frame} unsupported")
        if kind is ItemKind.TAKEOFF or (lat == 0 and lon == 0):
            # No position: take off / land wherever the vehicle is when it gets there.
            x = y = math.nan
            z = m.z if relative else m.z - self.frame.alt_m
        else:
            x, y, z = self._to_local(lat, lon, m.z, relative)
        return MissionItem(kind, x, y, z)

    def _mission_ack(self, msg, result: int, mission_type: int = mav.MAV_MISSION_TYPE_MISSION) -> None:
        self.send(mav.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(), result, mission_type))

    def _on_mission_request_list(self, msg, now: float) -> None:
        n = len(self._raw_mission) or (1 if self.ap.mission else 0)
        self.send(mav.MAVLink_mission_count_message(msg.get_srcSystem(), msg.get_srcComponent(), n,
                                                    mav.MAV_MISSION_TYPE_MISSION))

    def _on_mission_request(self, msg, now: float) -> None:
        raw = self._raw_mission
        if not (0 <= msg.seq < len(raw)):
            self._mission_ack(msg, mav.MAV_MISSION_INVALID_SEQUENCE)
            return
        m = raw[msg.seq]
        is_int = m.get_type() == "MISSION_ITEM_INT"
        x, y = (m.x, m.y) if is_int else (int(m.x * 1e7), int(m.y * 1e7))
        self.send(mav.MAVLink_mission_item_int_message(
            msg.get_srcSystem(), msg.get_srcComponent(), m.seq, m.frame, m.command, int(msg.seq == self.ap.mission_index + 1),
            m.autocontinue, m.param1, m.param2, m.param3, m.param4, x, y, m.z, mav.MAV_MISSION_TYPE_MISSION))

    def _on_mission_clear(self, msg, now: float) -> None:
        try:
            self.ap.set_mission([])
        except CommandDenied as exc:
            self.statustext(mav.MAV_SEVERITY_WARNING, str(exc))
            self._mission_ack(msg, mav.MAV_MISSION_DENIED)
            return
        self._raw_mission = []
        self._mission_ack(msg, mav.MAV_MISSION_ACCEPTED)

    def _on_mission_set_current(self, msg, now: float) -> None:
        if 1 <= msg.seq <= len(self.ap.mission):
            self.ap.mission_index = msg.seq - 1
            self.send(self.telemetry.mission_current())

    # ------------------------------------------------------------------ parameters
    def _param_value(self, name: str) -> mav.MAVLink_param_value_message:
        names = self.ap.params.names
        return mav.MAVLink_param_value_message(name.encode(), self.ap.params.get(name), mav.MAV_PARAM_TYPE_REAL32,
                                               len(names), names.index(name))

    def _on_param_list(self, msg, now: float) -> None:
        for name in self.ap.params.names:
            self.send(self._param_value(name))

    def _on_param_read(self, msg, now: float) -> None:
        names = self.ap.params.names
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
        name = name.rstrip("\x00")
        if msg.param_index >= 0:
            if msg.param_index < len(names):
                self.send(self._param_value(names[msg.param_index]))
            return
        if name in names:
            self.send(self._param_value(name))

    def _on_param_set(self, msg, now: float) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
        name = name.rstrip("\x00")
        if name not in self.ap.params.names:
            self.statustext(mav.MAV_SEVERITY_WARNING, f"Unknown parameter {name}"[:50])
            return
        why = self.ap.params.set(name, float(msg.param_value)) if math.isfinite(msg.param_value) else f"{name}: not finite"
        if why:
            self.statustext(mav.MAV_SEVERITY_WARNING, why[:50])
        self.send(self._param_value(name))   # the value now in force, changed or not

    def close(self) -> None:
        self.conn.close()
