"""MAVLink telemetry messages built from the autopilot's state (what a real ArduCopter streams).

Conventions converted here: local ENU (x east, y north, z up) -> MAVLink NED (x north,
y east, z down); ENU yaw -> heading clockwise from north; positions -> WGS84 through the
world's `LocalFrame`.  The EKF origin (LOCAL_POSITION_NED's zero) is the world origin.

As ArduCopter does before its EKF has an origin: GLOBAL_POSITION_INT is all zeros, there is
no LOCAL_POSITION_NED and no HOME_POSITION (a builder returns None: nothing is sent), and
GPS_RAW_INT has no fix until the receiver has one.
"""
from __future__ import annotations

import math

from agents.geometry.geodesy import LocalFrame, enu_yaw_to_heading
from fleetd.drone.mavlink_io import mav
from sim_backends.world.autopilot import Autopilot, Mode

# ArduCopter 4.5.0, official release.
FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (0 << 8) | 255
CAPABILITIES = (mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
           | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_SENSOR_GPS
           | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
           | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
           | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
           | mav.MAV_SYS_STATUS_SENSOR_BATTERY)
# EKF_STATUS_REPORT flags (ESTIMATOR_STATUS_FLAGS): before the origin ArduPilot's EKF is in
# constant-position mode with attitude and vertical states only; after it, a relative
# position first, then (ready to arm) the absolute one too.
EKF_NO_ORIGIN = (mav.ESTIMATOR_ATTITUDE | mav.ESTIMATOR_VELOCITY_VERT | mav.ESTIMATOR_POS_VERT_ABS
                 | mav.ESTIMATOR_CONST_POS_MODE)
EKF_RELATIVE = (mav.ESTIMATOR_ATTITUDE | mav.ESTIMATOR_VELOCITY_HORIZ | mav.ESTIMATOR_VELOCITY_VERT
                | mav.ESTIMATOR_POS_HORIZ_REL | mav.ESTIMATOR_POS_VERT_ABS | mav.ESTIMATOR_PRED_POS_HORIZ_REL)
EKF_USING_GPS = (mav.ESTIMATOR_ATTITUDE | mav.ESTIMATOR_VELOCITY_HORIZ | mav.ESTIMATOR_VELOCITY_VERT
                 | mav.ESTIMATOR_POS_HORIZ_REL | mav.ESTIMATOR_POS_HORIZ_ABS | mav.ESTIMATOR_POS_VERT_ABS
                 | mav.ESTIMATOR_PRED_POS_HORIZ_REL | mav.ESTIMATOR_PRED_POS_HORIZ_ABS)


class Telemetry:
    """Builds each streamed message; ``boot_ms`` is the vehicle's time since boot."""

    def __init__(self, ap: Autopilot, frame: LocalFrame):
        self.ap = ap
        self.frame = frame

    def geodetic(self, x: float, y: float, z: float) -> tuple[int, int, int]:
        lat, lon, alt = self.frame.to_geodetic(x, y, z)
        return int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000))

    def heartbeat(self) -> mav.MAVLink_heartbeat_message:
        ap = self.ap
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
        if ap.mode in (Mode.GUIDED, Mode.AUTO, Mode.RTL, Mode.LOITER, Mode.LAND):
            base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        if ap.mode is Mode.AUTO:
            base |= mav.MAV_MODE_FLAG_AUTO_ENABLED
        if ap.armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        status = mav.MAV_STATE_CRITICAL if (ap.gcs_failsafe or ap.battery_failsafe) and ap.flying else (
            mav.MAV_STATE_ACTIVE if ap.armed else mav.MAV_STATE_STANDBY)
        return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                             int(ap.mode), status, 3)

    def sys_status(self) -> mav.MAVLink_sys_status_message:
        b = self.ap.battery
        # The pre-arm bit is present and enabled always, healthy when the pre-arm checks pass.
        prearm = mav.MAV_SYS_STATUS_PREARM_CHECK
        health = SENSORS | (prearm if self.ap.prearm_ok else 0)
        return mav.MAVLink_sys_status_message(SENSORS | prearm, SENSORS | prearm, health, 150, int(b.voltage_v * 1000),
                                              int(b.current_a * 100), int(round(b.remaining * 100)), 0, 0, 0, 0, 0, 0)

    def gps_raw_int(self, boot_ms: int) -> mav.MAVLink_gps_raw_int_message:
        if not self.ap.gps_fixed:
            return mav.MAVLink_gps_raw_int_message(boot_ms * 1000, mav.GPS_FIX_TYPE_NO_FIX, 0, 0, 0, 9999, 9999,
                                                   0, 65535, 0)
        s = self.ap.state
        lat, lon, alt = self.geodetic(s.x, s.y, s.z)
        speed = math.hypot(s.vx, s.vy)
        cog = int(math.degrees(enu_yaw_to_heading(math.atan2(s.vy, s.vx))) * 100) % 36000 if speed > 0.2 else 65535
        return mav.MAVLink_gps_raw_int_message(boot_ms * 1000, mav.GPS_FIX_TYPE_3D_FIX, lat, lon, alt, 80, 120,
                                               int(speed * 100), cog, 14)

    def global_position_int(self, boot_ms: int) -> mav.MAVLink_global_position_int_message:
        s = self.ap.state
        hdg = int(math.degrees(enu_yaw_to_heading(s.yaw)) * 100) % 36000
        if not self.ap.position_ok:   # no EKF origin yet: ArduCopter sends zeros
            return mav.MAVLink_global_position_int_message(boot_ms, 0, 0, 0, 0, 0, 0, 0, hdg)
        lat, lon, alt = self.geodetic(s.x, s.y, s.z)
        return mav.MAVLink_global_position_int_message(boot_ms, lat, lon, alt, int(round((s.z - self.ap.home[2]) * 1000)),
                                                       int(s.vy * 100), int(s.vx * 100), int(-s.vz * 100), hdg)

    def ekf_status_report(self) -> mav.MAVLink_ekf_status_report_message:
        ap = self.ap
        flags = EKF_USING_GPS if ap.ekf_ready else EKF_RELATIVE if ap.position_ok else EKF_NO_ORIGIN
        pos = 0.05 if self.ap.position_ok else 0.0
        return mav.MAVLink_ekf_status_report_message(flags, 0.05, pos, 0.05, 0.03, 0.0, 0.0)

    def local_position_ned(self, boot_ms: int) -> mav.MAVLink_local_position_ned_message | None:
        if not self.ap.position_ok:
            return None
        s = self.ap.state
        # The world frame's origin is at ground level: height above home is height in the frame.
        return mav.MAVLink_local_position_ned_message(boot_ms, s.y, s.x, -s.z, s.vy, s.vx, -s.vz)

    def attitude(self, boot_ms: int) -> mav.MAVLink_attitude_message:
        s = self.ap.state
        heading = enu_yaw_to_heading(s.yaw)
        if heading > math.pi:
            heading -= 2 * math.pi
        return mav.MAVLink_attitude_message(boot_ms, s.roll, s.pitch, heading, 0.0, 0.0, 0.0)

    def home_position(self) -> mav.MAVLink_home_position_message | None:
        if not self.ap.home_set:
            return None
        hx, hy, hz = self.ap.home
        lat, lon, alt = self.geodetic(hx, hy, hz)
        return mav.MAVLink_home_position_message(lat, lon, alt, hy, hx, -hz, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0)

    def extended_sys_state(self) -> mav.MAVLink_extended_sys_state_message:
        ap = self.ap
        if not ap.armed or ap.land_complete:
            landed = mav.MAV_LANDED_STATE_ON_GROUND
        elif ap.landing:
            landed = mav.MAV_LANDED_STATE_LANDING
        elif ap.state.vz > 0.3 and ap.state.z < 3.0:
            landed = mav.MAV_LANDED_STATE_TAKEOFF
        else:
            landed = mav.MAV_LANDED_STATE_IN_AIR
        return mav.MAVLink_extended_sys_state_message(mav.MAV_VTOL_STATE_UNDEFINED, landed)

    def battery_status(self) -> mav.MAVLink_battery_status_message:
        b = self.ap.battery
        cell_mv = int(b.voltage_v / b.cells * 1000)
        cells = [cell_mv] * min(b.cells, 10) + [65535] * (10 - min(b.cells, 10))
        return mav.MAVLink_battery_status_message(0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, 32767,
                                                  cells, int(b.current_a * 100), int(b.consumed_mah), -1,
                                                  int(round(b.remaining * 100)))

    def mission_current(self) -> mav.MAVLink_mission_current_message:
        # ArduPilot numbers the home item 0: the first uploaded item is seq 1.
        return mav.MAVLink_mission_current_message(self.ap.mission_index + 1)

    def autopilot_version(self) -> mav.MAVLink_autopilot_version_message:
        return mav.MAVLink_autopilot_version_message(CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8,
                                                     [0] * 8, 0x1209, 0x5740, self.ap.spec.system_id)
