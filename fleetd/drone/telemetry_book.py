"""`TelemetryBook`: what the vehicle last said, each part with its age and whether it means anything (pure).

The link's reader feeds it every message from the vehicle with the station's monotonic
time; `snapshot` answers a `DroneTelemetry`.  No I/O, no clock of its own.

What it will not report (issue 15, measured on ArduCopter 4.7 SITL):

* a position from GLOBAL_POSITION_INT with lat = lon = 0 (ArduCopter sends zeros until its
  EKF has an origin), while GPS_RAW_INT says there is no 3D fix, or while EKF_STATUS_REPORT
  says the EKF has no absolute horizontal position (or is in constant-position mode);
* anything older than ``stale_after_s``: the value turns NaN / None with the reason, so a
  vehicle that stopped streaming (a reboot with wiped parameters) never shows a frozen one.

Landed / in air comes from EXTENDED_SYS_STATE while it is fresh (ArduCopter puts it in no
stream group: it must be asked for), else from arming, height above home and vertical
speed.  A vehicle reboot shows as ``time_boot_ms`` going back (`update` returns True).
Frames: positions in the local ENU frame (metres) through the world's `LocalFrame`.
"""
from __future__ import annotations

import math

from agents.geometry.geodesy import LocalFrame, heading_to_enu_yaw
from fleetd.drone import DroneTelemetry, Flight, LinkState, StreamStatus
from fleetd.drone.mavlink_io import mav

PART_OF = {"GLOBAL_POSITION_INT": "position", "ATTITUDE": "attitude", "SYS_STATUS": "battery",
           "GPS_RAW_INT": "gps", "EXTENDED_SYS_STATE": "landed", "MISSION_CURRENT": "mission",
           "EKF_STATUS_REPORT": "ekf", "HOME_POSITION": "home"}
EVENT_PARTS = ("home",)           # sent on change, not streamed: never stale
EKF_POSITION = mav.ESTIMATOR_POS_HORIZ_ABS
EKF_BAD = mav.ESTIMATOR_CONST_POS_MODE | mav.ESTIMATOR_GPS_GLITCH | mav.ESTIMATOR_ACCEL_ERROR
LANDED_STATES = {mav.MAV_LANDED_STATE_ON_GROUND: Flight.ON_GROUND, mav.MAV_LANDED_STATE_TAKEOFF: Flight.TAKING_OFF,
                 mav.MAV_LANDED_STATE_IN_AIR: Flight.IN_AIR, mav.MAV_LANDED_STATE_LANDING: Flight.LANDING}
ON_GROUND_ALT_M = 1.0             # inferred: armed, below this above home and hardly moving vertically
ON_GROUND_VZ_MPS = 0.5
REBOOT_BACKSTEP_MS = 2000         # time_boot_ms going back by more than this is a reboot


class TelemetryBook:
    def __init__(self, frame: LocalFrame, stale_after_s: float = 3.0):
        self.frame = frame
        self.stale_after_s = stale_after_s
        self.armed = False
        self.mode = "UNKNOWN"
        self._last: dict[str, tuple[object, float]] = {}     # part -> (message, station time)
        self._boot_ms: int | None = None

    def reset(self) -> None:
        """Forget everything the vehicle said (it rebooted): nothing old may pass for new."""
        self._last.clear()
        self._boot_ms = None

    def update(self, msg, now: float) -> bool:
        """Take one message from the vehicle; True when it shows the vehicle rebooted."""
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self.armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
            return False
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None:
            rebooted = self._boot_ms is not None and boot_ms + REBOOT_BACKSTEP_MS < self._boot_ms
            self._boot_ms = boot_ms
            if rebooted:
                self.reset()
                self._boot_ms = boot_ms
                self._last[PART_OF.get(kind, kind)] = (msg, now)
                return True
        part = PART_OF.get(kind)
        if part is not None:
            self._last[part] = (msg, now)
        return False

    # ------------------------------------------------------------------ reading
    def _fresh(self, part: str, now: float):
        """(message, None) when fresh, else (None, why not)."""
        got = self._last.get(part)
        if got is None:
            return None, "not received"
        msg, at = got
        if part not in EVENT_PARTS and now - at > self.stale_after_s:
            return None, f"stale: last {msg.get_type()} {now - at:.1f} s ago (limit {self.stale_after_s:g} s)"
        return msg, None

    def _position(self, now: float, why: dict):
        pos, reason = self._fresh("position", now)
        if pos is None:
            why["position"] = f"no GLOBAL_POSITION_INT ({reason})"
            return None
        if pos.lat == 0 and pos.lon == 0:
            why["position"] = "the vehicle has no position yet (GLOBAL_POSITION_INT is zero: no EKF origin)"
            return None
        gps, _ = self._fresh("gps", now)
        if gps is not None and gps.fix_type < mav.GPS_FIX_TYPE_3D_FIX:
            why["position"] = f"no 3D GPS fix (GPS_RAW_INT fix type {gps.fix_type})"
            return None
        ekf, _ = self._fresh("ekf", now)
        if ekf is not None and (not ekf.flags & EKF_POSITION or ekf.flags & EKF_BAD):
            why["position"] = f"the EKF has no absolute horizontal position (EKF_STATUS_REPORT flags 0x{ekf.flags:x})"
            return None
        return pos

    def _flight(self, now: float, pos, rel_alt: float, vz: float, why: dict) -> tuple[Flight, str]:
        ext, reason = self._fresh("landed", now)
        if ext is not None and ext.landed_state in LANDED_STATES:
            return LANDED_STATES[ext.landed_state], "extended_sys_state"
        if not self.armed:
            return Flight.ON_GROUND, "inferred"
        if pos is None:
            why["landed"] = f"no EXTENDED_SYS_STATE ({reason}) and no position to infer it from"
            return Flight.UNKNOWN, ""
        if rel_alt < ON_GROUND_ALT_M and abs(vz) < ON_GROUND_VZ_MPS:
            return Flight.ON_GROUND, "inferred"
        if rel_alt < 3.0 and abs(vz) >= ON_GROUND_VZ_MPS:
            return (Flight.TAKING_OFF if vz > 0 else Flight.LANDING), "inferred"
        return Flight.IN_AIR, "inferred"

    def snapshot(self, now: float, link: LinkState, reconnects: int, wall_s: float | None = None) -> DroneTelemetry:
        why: dict[str, str] = {}
        nan = math.nan
        pos = self._position(now, why)
        x = y = alt = rel_alt = nan
        vx = vy = vz = 0.0
        yaw = nan
        if pos is not None:
            x, y, _ = self.frame.to_local(pos.lat / 1e7, pos.lon / 1e7, self.frame.alt_m)
            alt = pos.alt / 1000.0 - self.frame.alt_m
            rel_alt = pos.relative_alt / 1000.0
            vx, vy, vz = pos.vy / 100.0, pos.vx / 100.0, -pos.vz / 100.0
            if pos.hdg != 65535:
                yaw = heading_to_enu_yaw(math.radians(pos.hdg / 100.0))
        att, reason = self._fresh("attitude", now)
        if att is not None:
            yaw = heading_to_enu_yaw(att.yaw % (2 * math.pi))
        elif not math.isfinite(yaw):
            why["attitude"] = f"no ATTITUDE ({reason})"
        volt, pct = nan, -1
        sys_status, reason = self._fresh("battery", now)
        prearm = None
        if sys_status is not None:
            if sys_status.voltage_battery != 65535:
                volt = sys_status.voltage_battery / 1000.0
            pct = sys_status.battery_remaining
            if sys_status.onboard_control_sensors_present & mav.MAV_SYS_STATUS_PREARM_CHECK:
                prearm = bool(sys_status.onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK)
        else:
            why["battery"] = f"no SYS_STATUS ({reason})"
        gps, reason = self._fresh("gps", now)
        if gps is None:
            why["gps"] = f"no GPS_RAW_INT ({reason})"
        ekf, reason = self._fresh("ekf", now)
        if ekf is None:
            why["ekf"] = f"no EKF_STATUS_REPORT ({reason})"
        home = None
        hp, _ = self._fresh("home", now)
        if hp is not None:
            hx, hy, hz = self.frame.to_local(hp.latitude / 1e7, hp.longitude / 1e7, hp.altitude / 1000.0)
            home = (hx, hy, hz)
        else:
            why["home"] = "no HOME_POSITION yet (the vehicle sets home once its EKF has an origin)"
        mission, _ = self._fresh("mission", now)
        flight, source = self._flight(now, pos, rel_alt, vz, why)
        landed = None if flight is Flight.UNKNOWN else flight is Flight.ON_GROUND
        ages = {part: round(now - at, 3) for part, (_m, at) in self._last.items()}
        stamp = 0.0
        if pos is not None:
            stamp = (wall_s if wall_s is not None else 0.0) - ages["position"]
        return DroneTelemetry(
            link, self.armed, self.mode, x, y, alt, vx, vy, vz, yaw, volt, pct, landed, home,
            mission.seq if mission is not None else -1, stamp, reconnects, rel_alt_m=rel_alt, flight=flight,
            landed_source=source, gps_fix=gps.fix_type if gps is not None else None,
            satellites=gps.satellites_visible if gps is not None else None,
            ekf_flags=ekf.flags if ekf is not None else None, prearm_ok=prearm, ages_s=ages, unavailable=why)


# The streams whose news decides readiness: until each asked-for one has arrived, silence is not "ready".
READINESS_STREAMS = ("GLOBAL_POSITION_INT", "GPS_RAW_INT", "EKF_STATUS_REPORT", "SYS_STATUS")


def arming_readiness(t: DroneTelemetry | None, streams: list[StreamStatus] | None = None) -> str | None:
    """Why the vehicle cannot be armed and flown from the ground now, or None when it can.

    Needs: the link up, a position that means something (fix, EKF origin, EKF absolute
    position), the vehicle's own pre-arm checks passing where it reports them, and (given the
    link's ``streams``) every asked-for stream that could say otherwise to have arrived."""
    if t is None:
        return "waiting for the vehicle's first heartbeat"
    if t.link is not LinkState.CONNECTED:
        return f"the drone link is {t.link.value}"
    if not t.has_position:
        return t.unavailable.get("position", "no position")
    pending = [s.name for s in streams or () if s.name in READINESS_STREAMS and s.state in ("not_asked", "requested")]
    if pending:
        return f"waiting for {', '.join(pending)} (asked for, not arrived yet)"
    if t.prearm_ok is False:
        return "the vehicle's pre-arm checks fail"
    return None
