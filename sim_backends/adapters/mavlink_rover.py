"""`MavlinkRover`: a simulated ground robot's MAVLink 2 face, speaking like ArduPilot Rover.

Like Rover with its MAVn_* stream rates unset, it sends only HEARTBEAT (type GROUND_ROVER,
the mode in ``custom_mode``) until asked: MAV_CMD_SET_MESSAGE_INTERVAL per message, or
REQUEST_DATA_STREAM per stream group (ArduPilot's groups, `STREAM_GROUPS`).  It answers
COMMAND_LONG / COMMAND_INT (arm/disarm, DO_SET_MODE, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE)
with COMMAND_ACK, a refusal with a STATUSTEXT saying why; SET_MODE; and GUIDED targets by
SET_POSITION_TARGET_LOCAL_NED with velocity and yaw rate (frames LOCAL_NED, LOCAL_OFFSET_NED,
BODY_NED, BODY_OFFSET_NED; forward speed and turn rate, as Rover's speed-and-turn-rate
control; a target asking for a position or a heading is counted in ``unsupported_targets``
and ignored).  With a signing key it signs everything and drops unsigned frames.

Frames: LOCAL_POSITION_NED is the vehicle's own local frame (x north, y east, from its EKF
origin), fed from the robot's wheel odometry; ATTITUDE's yaw is clockwise from north.
"""
from __future__ import annotations

import logging
import math

from agents.geometry.geodesy import LocalFrame, enu_yaw_to_heading
from fleetd.drone.mavlink_io import mav, mavutil
from sim_backends.adapters.mavlink_poll import drain
from sim_backends.adapters.mavlink_vehicle import STREAM_GROUPS
from sim_backends.world.rover_autopilot import FORCE_DISARM_MAGIC, RoverAutopilot, RoverDenied, RoverMode

log = logging.getLogger(__name__)

# Type-mask bits of SET_POSITION_TARGET_*: position x/y/z, velocity, acceleration, force, yaw, yaw rate.
POS_IGNORE, VEL_IGNORE, ACC_IGNORE, YAW_IGNORE, YAW_RATE_IGNORE = 0b111, 0b111000, 0b111000000, 1024, 2048
BODY_FRAMES = (mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED)
LOCAL_FRAMES = (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED)
EKF_GOOD = (mav.EKF_ATTITUDE | mav.EKF_VELOCITY_HORIZ | mav.EKF_POS_HORIZ_REL | mav.EKF_POS_HORIZ_ABS
            | mav.EKF_PRED_POS_HORIZ_REL | mav.EKF_PRED_POS_HORIZ_ABS)


class RoverPose:
    """What the vehicle knows of itself at a step: the truth it is driven by (world ENU, m, rad),
    its wheel odometry pose (its own frame), and a GPS fix (world ENU and 1-sigma, m) or None."""

    def __init__(self, x, y, yaw, v, omega, odom, gps):
        self.x, self.y, self.yaw, self.v, self.omega = x, y, yaw, v, omega
        self.odom = odom
        self.gps = gps


class MavlinkRover:
    def __init__(self, autopilot: RoverAutopilot, frame: LocalFrame, url: str, system_id: int = 1,
                 signing_key: bytes | None = None):
        self.ap = autopilot
        self.frame = frame
        self.sysid = system_id
        self.conn = mavutil.mavlink_connection(url, source_system=system_id, source_component=1, dialect="ardupilotmega")
        self.conn.mav.robust_parsing = True
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=None)
        self.rates = {mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0}
        self._next_due = {mav.MAVLINK_MSG_ID_HEARTBEAT: 0.0}
        self.pose: RoverPose | None = None
        self._boot_ms = 0
        self.bad_messages = 0
        self.unsupported_targets = 0
        self.targets = 0
        self._builders = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat, mav.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            mav.MAVLINK_MSG_ID_GPS_RAW_INT: self._gps_raw_int,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position_int,
            mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._local_position_ned,
            mav.MAVLINK_MSG_ID_ATTITUDE: self._attitude, mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT: self._ekf_status,
        }

    # ------------------------------------------------------------------ I/O
    def send(self, msg) -> None:
        try:
            self.conn.mav.send(msg)
        except OSError as exc:
            log.debug("send failed: %s", exc)

    def poll(self, now: float) -> None:
        self._boot_ms = int(now * 1000)
        self.bad_messages += drain(self.conn, self._handle)

    def publish(self, now: float, pose: RoverPose) -> None:
        self._boot_ms = int(now * 1000)
        self.pose = pose
        for severity, text in self.ap.take_events().texts:
            self.send(mav.MAVLink_statustext_message(severity, text[:50].encode()))
        for mid, rate in self.rates.items():
            if rate <= 0 or now < self._next_due[mid]:
                continue
            self._next_due[mid] = max(self._next_due[mid] + 1.0 / rate, now)
            msg = self._builders[mid]()
            if msg is not None:
                self.send(msg)

    def close(self) -> None:
        self.conn.close()

    # ------------------------------------------------------------------ what it sends
    def _heartbeat(self):
        ap = self.ap
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if ap.armed else 0)
        if ap.mode is RoverMode.GUIDED:
            base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        status = mav.MAV_STATE_CRITICAL if ap.failsafe else mav.MAV_STATE_ACTIVE if ap.armed else mav.MAV_STATE_STANDBY
        return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GROUND_ROVER, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                             int(ap.mode), status, 3)

    def _sys_status(self):
        v = self.ap.battery_v
        pct = int(max(0.0, min(100.0, (v - 10.5) / (12.6 - 10.5) * 100)))
        return mav.MAVLink_sys_status_message(0, 0, 0, 100, int(v * 1000), 150, pct, 0, 0, 0, 0, 0, 0)

    def _geodetic(self, x: float, y: float) -> tuple[int, int]:
        lat, lon, _ = self.frame.to_geodetic(x, y, 0.0)
        return int(round(lat * 1e7)), int(round(lon * 1e7))

    def _gps_raw_int(self):
        p, ap = self.pose, self.ap
        if p is None or not ap.gps_fix or p.gps is None:
            return mav.MAVLink_gps_raw_int_message(self._boot_ms * 1000, 1, 0, 0, 0, 9999, 9999, 0, 0, 0)
        gx, gy, std = p.gps
        lat, lon = self._geodetic(gx, gy)
        hdop = max(std / 2.5, 0.6)
        return mav.MAVLink_gps_raw_int_message(self._boot_ms * 1000, 3, lat, lon, int(self.frame.alt_m * 1000),
                                               int(hdop * 100), int(hdop * 150), int(abs(p.v) * 100),
                                               int(math.degrees(enu_yaw_to_heading(p.yaw)) * 100) % 36000, 12,
                                               int(self.frame.alt_m * 1000), int(std * 1000), int(std * 1500), 30, 0, 0)

    def _global_position_int(self):
        p = self.pose
        if p is None or not self.ap.has_position:
            return mav.MAVLink_global_position_int_message(self._boot_ms, 0, 0, 0, 0, 0, 0, 0, 65535)
        lat, lon = self._geodetic(p.x, p.y)
        vn, ve = p.v * math.sin(p.yaw), p.v * math.cos(p.yaw)
        return mav.MAVLink_global_position_int_message(self._boot_ms, lat, lon, int(self.frame.alt_m * 1000), 0,
                                                       int(vn * 100), int(ve * 100), 0,
                                                       int(math.degrees(enu_yaw_to_heading(p.yaw)) * 100) % 36000)

    def _local_position_ned(self):
        p = self.pose
        if p is None or not self.ap.has_position:
            return None                  # no EKF origin: Rover sends no local position
        ox, oy, oyaw = p.odom
        return mav.MAVLink_local_position_ned_message(self._boot_ms, oy, ox, 0.0, p.v * math.sin(oyaw),
                                                      p.v * math.cos(oyaw), 0.0)

    def _attitude(self):
        p = self.pose
        if p is None:
            return None
        yaw_ned = math.remainder(enu_yaw_to_heading(p.odom[2]), 2 * math.pi)
        return mav.MAVLink_attitude_message(self._boot_ms, 0.0, 0.0, yaw_ned, 0.0, 0.0, -p.omega)

    def _ekf_status(self):
        flags = EKF_GOOD if self.ap.has_position else (mav.EKF_ATTITUDE | mav.EKF_CONST_POS_MODE)
        return mav.MAVLink_ekf_status_report_message(flags, 0.05, 0.05, 0.05, 0.05, 0.0)

    # ------------------------------------------------------------------ what it takes
    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.get_srcSystem() == self.ap.params.SYSID_MYGCS:     # as ArduPilot: only its GCS's count
                self.ap.gcs_heartbeat()
            return
        if getattr(msg, "target_system", 0) not in (0, self.sysid):
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            p = (msg.param1, msg.param2, msg.param3, msg.param4)
            self._command(msg.command, p, msg)
        elif kind == "SET_MODE":
            try:
                self.ap.set_mode(int(msg.custom_mode))
            except RoverDenied as exc:
                self._text(str(exc))
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self._target(msg)
        elif kind == "REQUEST_DATA_STREAM":
            groups = STREAM_GROUPS.keys() if msg.req_stream_id == mav.MAV_DATA_STREAM_ALL else (
                [msg.req_stream_id] if msg.req_stream_id in STREAM_GROUPS else [])
            for group in groups:
                for mid in STREAM_GROUPS[group]:
                    if mid in self._builders:
                        self.rates[mid] = float(msg.req_message_rate) if msg.start_stop else 0.0
                        self._next_due.setdefault(mid, 0.0)

    def _text(self, text: str, severity: int = mav.MAV_SEVERITY_WARNING) -> None:
        self.send(mav.MAVLink_statustext_message(severity, text[:50].encode()))

    def _ack(self, command: int, result: int, msg) -> None:
        self.send(mav.MAVLink_command_ack_message(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _command(self, command: int, p: tuple, msg) -> None:
        ap = self.ap
        try:
            if command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
                if p[0] == 1:
                    ap.arm()
                elif p[0] == 0:
                    ap.disarm(force=int(p[1]) == FORCE_DISARM_MAGIC)
                else:
                    raise RoverDenied(f"Arm/disarm: param1 {p[0]:g} must be 0 or 1")
            elif command == mav.MAV_CMD_DO_SET_MODE:
                if not int(p[0]) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                    raise RoverDenied("Set mode: only custom modes are supported")
                ap.set_mode(int(p[1]))
            elif command == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
                mid, interval = int(p[0]), float(p[1])
                if mid not in self._builders:
                    raise RoverDenied(f"Set message interval: message {mid} not streamed")
                self.rates[mid] = 0.0 if interval < 0 else (1.0 if mid == 0 else 0.0) if interval == 0 else 1e6 / interval
                self._next_due.setdefault(mid, 0.0)
            elif command == mav.MAV_CMD_REQUEST_MESSAGE:
                mid = int(p[0])
                if mid not in self._builders:
                    raise RoverDenied(f"Request message: message {mid} not available")
                self._ack(command, mav.MAV_RESULT_ACCEPTED, msg)
                if (built := self._builders[mid]()) is not None:
                    self.send(built)
                return
            else:
                self._ack(command, mav.MAV_RESULT_UNSUPPORTED, msg)
                return
        except RoverDenied as exc:
            self._text(str(exc))
            self._ack(command, mav.MAV_RESULT_DENIED, msg)
            return
        self._ack(command, mav.MAV_RESULT_ACCEPTED, msg)

    def _target(self, msg) -> None:
        mask, frame = msg.type_mask, msg.coordinate_frame
        speed_and_turn = (mask & POS_IGNORE == POS_IGNORE and mask & VEL_IGNORE != VEL_IGNORE
                          and not mask & YAW_RATE_IGNORE and mask & YAW_IGNORE)
        if not speed_and_turn or frame not in BODY_FRAMES + LOCAL_FRAMES:
            self.unsupported_targets += 1
            return
        if not all(math.isfinite(v) for v in (msg.vx, msg.vy, msg.yaw_rate)):
            self.bad_messages += 1
            return
        if frame in BODY_FRAMES:
            v = msg.vx
        else:                                 # NED velocity onto the heading
            yaw = self.pose.odom[2] if self.pose is not None else 0.0
            v = msg.vx * math.sin(yaw) + msg.vy * math.cos(yaw)
        if self.ap.velocity_target(float(v), -float(msg.yaw_rate)):
            self.targets += 1
