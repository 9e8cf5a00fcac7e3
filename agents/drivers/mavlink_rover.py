"""The ``mavlink`` driver: a base run by an ArduPilot Rover flight controller (``[driver.mavlink]``).

It follows Rover's conventions (docs/hardware.md):

1. connect (serial, UDP or TCP; MAVLink 2, signed with ``signing_key_file``), send the
   companion's heartbeat at ``heartbeat_hz`` (as system SYSID_MYGCS, so the vehicle's GCS
   failsafe hears it), wait for the vehicle's heartbeat;
2. ask for every stream of ``streams`` with MAV_CMD_SET_MESSAGE_INTERVAL (again after each
   reconnection: nothing is assumed to be sent unasked; a refused one is logged);
3. wait until the vehicle is ready: a 3D GPS fix (GPS_RAW_INT), an EKF with an absolute
   horizontal position (EKF_STATUS_REPORT) and a local position; then GUIDED (DO_SET_MODE),
   then arm (``arm = true``; otherwise wait for the operator to arm it), each asked again
   every second and its refusal quoted from the vehicle's STATUSTEXT;
4. engaged: body-frame speed and turn rate with SET_POSITION_TARGET_LOCAL_NED
   (MAV_FRAME_BODY_NED, type mask: velocity and yaw rate only) at ``command_hz``, zero once
   the agent's command expires (and Rover stops by itself 3 s after its last target).

Readings: odometry from LOCAL_POSITION_NED (north, east) and ATTITUDE (yaw clockwise from
north), or from ODOMETRY when the vehicle sends it; GPS fixes from GPS_RAW_INT (its h_acc,
else HDOP times ``uere_m``, as the 1-sigma); the battery from SYS_STATUS.

Faults, latched until the operator's rejoin (`reclaim`, which sets GUIDED and arms again):
the vehicle silent for ``link_timeout_s``; its mode changed by someone else (the pilot's
mode switch, another GCS, a failsafe's HOLD); disarmed under way; a failsafe (system status
CRITICAL or EMERGENCY, with its text); not ready within ``ready_timeout_s``.
"""
from __future__ import annotations

import logging
import math
import threading
from collections import deque

from agents.agent.readings import SensorReadings
from agents.config.drivers import MavlinkDriverConfig
from agents.drivers.device_loop import DeviceFault, DeviceLoop
from agents.drivers.driver import DriverContext, register_driver
from agents.geometry.geodesy import LocalFrame
from agents.runtime.clock import Clock
from agents.wire.messages import GpsFix, Odometry, VelocityCommand

log = logging.getLogger(__name__)

GUIDED = 15                                  # Rover's custom mode numbers
ROVER_MODES = {0: "MANUAL", 1: "ACRO", 3: "STEERING", 4: "HOLD", 5: "LOITER", 6: "FOLLOW", 7: "SIMPLE",
               8: "DOCK", 9: "CIRCLE", 10: "AUTO", 11: "RTL", 12: "SMART_RTL", 15: "GUIDED", 16: "INITIALISING"}
# SET_POSITION_TARGET type mask: ignore position (1|2|4), acceleration (64|128|256) and yaw (1024):
# velocity and yaw rate are used.
VELOCITY_AND_YAW_RATE = 0b0000_0101_1100_0111
RETRY_S = 1.0
STREAM_TRIES = 3          # a stream asked for this often and never arriving is given up (logged)
ODOMETRY_FRESH_S = 1.0


class RoverLink(DeviceLoop):
    def __init__(self, cfg: MavlinkDriverConfig, frame: LocalFrame, clock: Clock, robot_id: str, wall=None):
        super().__init__(f"vehicle {cfg.url}", 1.0 / cfg.command_hz)
        import time

        from agents.drivers.mavlink_io import mav   # here, not at the top: a board without the mavlink driver needs no pymavlink

        self.mav = mav
        self.cfg = cfg
        self.frame = frame
        self.clock = clock
        self.robot_id = robot_id
        self.wall = wall or time.monotonic          # link timing is the wall's, as the vehicle's
        self._lock = threading.Lock()
        self._cmd: VelocityCommand | None = None
        self._odom: list[Odometry] = []
        self._gps: list[GpsFix] = []
        self.battery: tuple[float | None, float | None] = (None, None)
        self.conn = None
        self.texts: deque[tuple[int, str]] = deque(maxlen=20)
        self._reclaim = threading.Event()
        self.ever_engaged = False     # a fault before the first engagement is "not up yet", not latched
        self._reset_session()

    def _reset_session(self) -> None:
        """What a (re)connection starts again: the vehicle's state as heard, and the streams."""
        self.heard_at: float | None = None
        self.mode: int | None = None
        self.armed = False
        self.system_status = 0
        self.gps_fix = 0
        self.ekf_flags = 0
        self.has_local = False
        self._yaw_ned: float | None = None
        self._yawspeed = 0.0
        self._odometry_msg_at: float | None = None
        self._streams_acked: set[int] = set()
        self._stream_tries: dict[str, int] = {}
        self._asked: dict[str, float] = {}
        self.engaged = False          # GUIDED and armed by this driver, commands go out
        self.waiting_since: float | None = None
        self._last_hb_sent = -1e9
        self._gps_usec = None
        self.refusal = ""             # the vehicle's last refusal, for the operator

    # -- the agent's side --
    def command(self, cmd: VelocityCommand) -> None:
        with self._lock:
            self._cmd = cmd

    def drain(self) -> tuple[list[Odometry], list[GpsFix]]:
        with self._lock:
            odom, gps, self._odom, self._gps = self._odom, self._gps, [], []
        return odom, gps

    def request_reclaim(self) -> None:
        self._reclaim.set()

    # -- the device thread --
    def open(self) -> None:
        from agents.drivers.mavlink_io import load_signing_key, mavutil

        cfg = self.cfg
        self.conn = mavutil.mavlink_connection(cfg.url, baud=cfg.baud, source_system=cfg.source_system,
                                               source_component=cfg.source_component, dialect="ardupilotmega",
                                               autoreconnect=True)
        self.conn.mav.robust_parsing = True
        if cfg.signing_key_file:
            self.conn.setup_signing(load_signing_key(cfg.signing_key_file), sign_outgoing=True,
                                    allow_unsigned_callback=None)
        self._reset_session()
        self.waiting_since = self.wall()

    def close_device(self) -> None:
        if self.conn is not None:
            try:
                self.conn.close()
            finally:
                self.conn = None

    def on_stop(self) -> None:
        if self.engaged:
            self._send_velocity(0.0, 0.0)
            self._mode(4)                     # HOLD: the agent is going away

    def _send(self, msg) -> None:
        self.conn.mav.send(msg)

    def _command_long(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self._send(self.mav.MAVLink_command_long_message(self.cfg.target_system, 1, command, 0, *p))

    def _mode(self, mode: int) -> None:
        self._command_long(self.mav.MAV_CMD_DO_SET_MODE, self.mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)

    def _send_velocity(self, v: float, omega: float) -> None:
        # body frame: x forward; NED's yaw rate is clockwise, the agent's omega counter-clockwise
        self._send(self.mav.MAVLink_set_position_target_local_ned_message(
            int(self.clock.now() * 1000) & 0xFFFFFFFF, self.cfg.target_system, 1, self.mav.MAV_FRAME_BODY_NED,
            VELOCITY_AND_YAW_RATE, 0, 0, 0, float(v), 0, 0, 0, 0, 0, 0, float(-omega)))

    def _due(self, what: str, every_s: float = RETRY_S) -> bool:
        now = self.wall()
        if now - self._asked.get(what, -1e9) >= every_s:
            self._asked[what] = now
            return True
        return False

    def cycle(self) -> None:
        self._receive()
        now = self.wall()
        if now - self._last_hb_sent >= 1.0 / self.cfg.heartbeat_hz:
            self._last_hb_sent = now
            self._send(self.mav.MAVLink_heartbeat_message(self.mav.MAV_TYPE_ONBOARD_CONTROLLER, self.mav.MAV_AUTOPILOT_INVALID,
                                                     0, 0, self.mav.MAV_STATE_ACTIVE, 3))
        if self._reclaim.is_set():
            self._reclaim.clear()
            self.fault.reclaim(force=True)
            self.engaged = False
            self.waiting_since = now
            self._asked.pop("mode", None)
            self._asked.pop("arm", None)
            log.info("%s: taken back on the operator's rejoin", self.fault.device)
        if self.heard_at is None:
            self._waiting(now, "waiting for the vehicle's heartbeat")
            return
        if now - self.heard_at > self.cfg.link_timeout_s:
            self.engaged = False
            self._streams_acked.clear()            # a vehicle back (rebooted) is asked again
            self._stream_tries.clear()
            self.report(f"vehicle silent for {now - self.heard_at:.1f} s (link lost)")
            return
        self._ask_streams()
        if self.engaged:
            self._watch_engaged()
        elif not self.fault.text or not self.ever_engaged:
            self._engage(now)
        self._drive()

    def _ask_streams(self) -> None:
        for name, hz in self.cfg.streams.items():
            mid = getattr(self.mav, f"MAVLINK_MSG_ID_{name}")
            if mid in self._streams_acked or not self._due(f"stream {name}"):
                continue
            tries = self._stream_tries[name] = self._stream_tries.get(name, 0) + 1
            if tries <= STREAM_TRIES:
                self._command_long(self.mav.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 1e6 / hz)
            elif tries == STREAM_TRIES + 1:
                log.warning("%s: the vehicle does not send %s (asked %d times)", self.fault.device, name, STREAM_TRIES)

    def _ready_reason(self) -> str | None:
        """Why the vehicle cannot be driven yet (None: it can)."""
        if self.gps_fix < 3:
            return "waiting for a 3D GPS fix"
        if not self.ekf_flags & self.mav.EKF_POS_HORIZ_ABS or self.ekf_flags & self.mav.EKF_CONST_POS_MODE:
            return "waiting for the EKF's position"
        if not self.has_local:
            return "waiting for LOCAL_POSITION_NED or ODOMETRY"
        return None

    def _waiting(self, now: float, why: str) -> None:
        """Not driving yet.  Until the vehicle was first engaged that is the robot's state ("not up
        yet": the robot is not in the group, and is not held for a rejoin); after
        ``ready_timeout_s`` it is a fault."""
        late = self.waiting_since is not None and now - self.waiting_since > self.cfg.ready_timeout_s
        said = f" ({self.refusal})" if self.refusal else ""
        if late:
            self.report(f"not ready after {self.cfg.ready_timeout_s:.0f} s: {why}{said}")
        elif not self.ever_engaged:
            self.report(f"{why}{said}")

    def _engage(self, now: float) -> None:
        why = self._ready_reason()
        if why is None and self.mode != GUIDED:
            why = "setting GUIDED"
            if self._due("mode"):
                self._mode(GUIDED)
        elif why is None and not self.armed:
            why = "arming" if self.cfg.arm else "waiting for the operator to arm the vehicle"
            if self.cfg.arm and self._due("arm", 2.0):
                self._command_long(self.mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if why is None:
            self.engaged = self.ever_engaged = True
            self.waiting_since = None
            self.refusal = ""
            log.info("%s: GUIDED and armed: driving", self.fault.device)
            return
        self._waiting(now, why)

    def _watch_engaged(self) -> None:
        """Someone else's hand on the vehicle is a fault: the driver does not fight it."""
        text = self._last_text()
        if self.system_status in (self.mav.MAV_STATE_CRITICAL, self.mav.MAV_STATE_EMERGENCY):
            self.engaged = False
            self.report(f"vehicle failsafe ({text or 'system status critical'})")
        elif self.mode != GUIDED:
            self.engaged = False
            name = ROVER_MODES.get(self.mode, str(self.mode))
            self.report(f"vehicle left GUIDED: now {name}" + (f" ({text})" if text else " (RC or another GCS)"))
        elif not self.armed:
            self.engaged = False
            self.report("vehicle disarmed" + (f" ({text})" if text else ""))

    def _last_text(self) -> str:
        recent = [t for sev, t in self.texts if sev <= 4]
        return recent[-1] if recent else ""

    def _drive(self) -> None:
        if not self.engaged or self.fault.text:
            return
        with self._lock:
            cmd = self._cmd
        now = self.clock.now()
        if cmd is not None and now <= cmd.deadline_s and not cmd.brake:
            self._send_velocity(cmd.v_mps, cmd.omega_radps)
        else:
            self._send_velocity(0.0, 0.0)

    # -- what the vehicle says --
    def _receive(self) -> None:
        while True:
            try:
                msg = self.conn.recv_match(blocking=False)
            except (OSError, ValueError) as exc:
                raise DeviceFault(f"connection lost ({exc})") from exc
            except Exception:
                continue                        # a frame pymavlink could not parse
            if msg is None:
                return
            if msg.get_srcSystem() != self.cfg.target_system:
                continue
            handler = getattr(self, f"_on_{msg.get_type().lower()}", None)
            if handler is not None:
                handler(msg)

    def _on_heartbeat(self, m) -> None:
        if m.get_srcComponent() != 1 or m.type == self.mav.MAV_TYPE_GCS:
            return
        if self.heard_at is None:
            log.info("%s: vehicle %d heard (type %d)", self.fault.device, self.cfg.target_system, m.type)
        self.heard_at = self.wall()
        self.mode = m.custom_mode
        self.armed = bool(m.base_mode & self.mav.MAV_MODE_FLAG_SAFETY_ARMED)
        self.system_status = m.system_status

    def _on_statustext(self, m) -> None:
        text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
        self.texts.append((m.severity, text.rstrip("\x00")))

    def _on_command_ack(self, m) -> None:
        if m.command == self.mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            # which stream this answers is not in the ack: the asked-for ones are settled as they arrive
            if m.result != self.mav.MAV_RESULT_ACCEPTED:
                log.warning("%s: a stream was refused (%s)", self.fault.device, self._last_text())
        elif m.result != self.mav.MAV_RESULT_ACCEPTED:
            self.refusal = self._last_text() or f"command {m.command} refused ({m.result})"

    def _stream_seen(self, name: str) -> None:
        self._streams_acked.add(getattr(self.mav, f"MAVLINK_MSG_ID_{name}"))

    def _on_gps_raw_int(self, m) -> None:
        self._stream_seen("GPS_RAW_INT")
        self.gps_fix = m.fix_type
        if m.fix_type < 3 or m.time_usec == self._gps_usec or (m.lat == 0 and m.lon == 0):
            return
        self._gps_usec = m.time_usec
        h_acc = getattr(m, "h_acc", 0) or 0
        std = h_acc / 1000.0 if h_acc > 0 else (m.eph / 100.0) * self.cfg.uere_m if m.eph not in (0, 65535) \
            else 10.0
        x, y, _ = self.frame.to_local(m.lat / 1e7, m.lon / 1e7, self.frame.alt_m)
        with self._lock:
            self._gps.append(GpsFix(stamp_s=self.clock.now(), robot_id=self.robot_id, x_m=x, y_m=y, std_m=max(std, 0.01)))
            del self._gps[:-50]

    def _on_global_position_int(self, m) -> None:
        self._stream_seen("GLOBAL_POSITION_INT")

    def _on_ekf_status_report(self, m) -> None:
        self._stream_seen("EKF_STATUS_REPORT")
        self.ekf_flags = m.flags

    def _on_sys_status(self, m) -> None:
        self._stream_seen("SYS_STATUS")
        v = m.voltage_battery / 1000.0 if m.voltage_battery != 65535 else None
        pct = float(m.battery_remaining) if m.battery_remaining >= 0 else None
        self.battery = (v, pct)

    def _on_attitude(self, m) -> None:
        self._stream_seen("ATTITUDE")
        self._yaw_ned, self._yawspeed = m.yaw, m.yawspeed

    def _on_local_position_ned(self, m) -> None:
        self._stream_seen("LOCAL_POSITION_NED")
        self.has_local = True
        if self._yaw_ned is None:
            return
        if self._odometry_msg_at is not None and self.wall() - self._odometry_msg_at < ODOMETRY_FRESH_S:
            return                              # ODOMETRY is arriving: that is the odometry
        yaw = math.remainder(math.pi / 2 - self._yaw_ned, 2 * math.pi)
        v = m.vy * math.cos(yaw) + m.vx * math.sin(yaw)        # NED velocity onto the heading
        self._push_odometry(m.y, m.x, yaw, v, -self._yawspeed)

    def _on_odometry(self, m) -> None:
        """ODOMETRY in a local NED frame (or FRD): position, attitude quaternion, body velocity."""
        self._odometry_msg_at = self.wall()
        self.has_local = True
        w, x, y, z = m.q
        yaw_ned = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        yaw = math.remainder(math.pi / 2 - yaw_ned, 2 * math.pi)
        self._push_odometry(m.y, m.x, yaw, m.vx, -m.yawspeed)

    def _push_odometry(self, east: float, north: float, yaw: float, v: float, omega: float) -> None:
        odo = Odometry(stamp_s=self.clock.now(), robot_id=self.robot_id, x_m=east, y_m=north, yaw_rad=yaw,
                       v_mps=v, omega_radps=omega)
        with self._lock:
            self._odom.append(odo)
            del self._odom[:-200]


class MavlinkRoverDriver:
    def __init__(self, ctx: DriverContext):
        o = ctx.cfg.origin
        self.link = RoverLink(ctx.cfg.driver.mavlink, LocalFrame(o.lat_deg, o.lon_deg, o.alt_m), ctx.clock,
                              ctx.robot_id).start()

    def read(self) -> SensorReadings:
        odom, gps = self.link.drain()
        v, pct = self.link.battery
        return SensorReadings(odometry=odom, gps=gps, fault=self.link.fault.text, battery_v=v, battery_pct=pct)

    def set_velocity(self, cmd: VelocityCommand) -> None:
        self.link.command(cmd)

    def reclaim(self) -> None:
        self.link.request_reclaim()

    def close(self) -> None:
        self.link.stop()


@register_driver("mavlink")
def make_mavlink_driver(ctx: DriverContext) -> MavlinkRoverDriver:
    return MavlinkRoverDriver(ctx)
