"""A simulated robot presented as hardware: its world robot bound to emulated devices.

`SimServer` hands each physics step's sensor messages of such a robot to its binding
instead of the bus, and lets the binding drive the robot:

* `RoverBinding`: an ArduPilot Rover flight controller (`RoverAutopilot` behind
  `MavlinkRover`) on a MAVLink URL; the world robot drives at what the autopilot commands;
* `PartsBinding`: a RoboClaw on a pty (its motors drive the robot, its encoders count the
  world's odometry), an RPLIDAR on a pty (the world's scans), and an NMEA receiver on a pty
  (the world's GPS fixes) that a real gpsd reads.

Device paths are ``<dir>/<robot>-roboclaw``, ``-rplidar`` and ``-gps`` (`device_paths`).
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

from agents.geometry import wrap_angle
from agents.geometry.geodesy import LocalFrame
from agents.wire.messages import GpsFix, LidarScan, Odometry, VelocityCommand, WireModel
from sim_backends.config.process_configs import ROVER_SYSID_BASE, device_paths
from sim_backends.config.scenario import RobotSpec, Scenario

log = logging.getLogger(__name__)

COMMAND_TTL_S = 0.05        # the motors' command to the world lasts two physics steps or so


class RoverBinding:
    def __init__(self, spec: RobotSpec, frame: LocalFrame, url: str, system_id: int, signing_key: bytes | None = None):
        from sim_backends.adapters.mavlink_rover import MavlinkRover
        from sim_backends.world.rover_autopilot import RoverAutopilot, RoverParams

        hw = spec.hardware
        self.spec = spec
        self.ap = RoverAutopilot(hw.gps_fix_s, hw.origin_s, RoverParams(FS_GCS_ENABLE=int(hw.fs_gcs_enable)))
        self.face = MavlinkRover(self.ap, frame, url, system_id, signing_key)
        self._odom = (0.0, 0.0, 0.0)
        self._gps: tuple[float, float, float] | None = None
        self._vel = (0.0, 0.0)

    def on_sensor(self, sensor: str, msg: WireModel) -> None:
        if isinstance(msg, Odometry):
            x0, y0, yaw0 = self.spec.pose          # the vehicle's local frame: its start pose, as the EKF's origin
            c, s = math.cos(yaw0), math.sin(yaw0)
            self._odom = (x0 + c * msg.x_m - s * msg.y_m, y0 + s * msg.x_m + c * msg.y_m, wrap_angle(yaw0 + msg.yaw_rad))
            self._vel = (msg.v_mps, msg.omega_radps)
        elif isinstance(msg, GpsFix):
            self._gps = (msg.x_m, msg.y_m, msg.std_m)

    def step(self, t: float, world) -> None:
        from sim_backends.adapters.mavlink_rover import RoverPose

        self.face.poll(t)
        v, omega, brake = self.ap.step(t)
        world.set_velocity(VelocityCommand(stamp_s=t, deadline_s=t + COMMAND_TTL_S, robot_id=self.spec.id,
                                           v_mps=v, omega_radps=omega, brake=brake))
        r = world.robots[self.spec.id].state
        self.face.publish(t, RoverPose(r.x, r.y, r.yaw, self._vel[0], self._vel[1], self._odom, self._gps))

    def close(self) -> None:
        self.face.close()


class PartsBinding:
    def __init__(self, spec: RobotSpec, frame: LocalFrame, directory: str | Path):
        from sim_backends.devices.gnss import NmeaReceiver
        from sim_backends.devices.pty_port import PtyPort
        from sim_backends.devices.roboclaw import RoboClawEmulator
        from sim_backends.devices.rplidar import RplidarEmulator

        hw = spec.hardware
        paths = device_paths(directory, spec.id)
        self.spec = spec
        counts_per_m = hw.counts_per_rev / (math.pi * hw.wheel_diameter_m)
        self.roboclaw = RoboClawEmulator(PtyPort(paths["roboclaw"]), counts_per_m=counts_per_m,
                                         track_m=hw.track_m).start()
        self.rplidar = RplidarEmulator(PtyPort(paths["rplidar"]), hw.lidar_mount_yaw_rad).start() \
            if spec.lidar is not None else None
        self.gps = NmeaReceiver(PtyPort(paths["gps"]), frame) if spec.gps is not None else None
        self._last_odom: Odometry | None = None
        self._v = 0.0
        self._yaw = spec.pose[2]

    def on_sensor(self, sensor: str, msg: WireModel) -> None:
        if isinstance(msg, Odometry):
            last = self._last_odom
            if last is not None:
                dx, dy = msg.x_m - last.x_m, msg.y_m - last.y_m
                ds = dx * math.cos(last.yaw_rad) + dy * math.sin(last.yaw_rad)
                self.roboclaw.on_odometry(ds, wrap_angle(msg.yaw_rad - last.yaw_rad))
            self._last_odom = msg
            self._v = msg.v_mps
        elif isinstance(msg, LidarScan) and self.rplidar is not None:
            self.rplidar.on_scan(msg.angle_min_rad, msg.angle_increment_rad, msg.ranges_m)
        elif isinstance(msg, GpsFix) and self.gps is not None:
            self.gps.on_fix(msg.stamp_s, msg.x_m, msg.y_m, msg.std_m, self._v, self._yaw)

    def step(self, t: float, world) -> None:
        v, omega, stopped = self.roboclaw.motion()
        world.set_velocity(VelocityCommand(stamp_s=t, deadline_s=t + COMMAND_TTL_S, robot_id=self.spec.id,
                                           v_mps=v, omega_radps=omega, brake=stopped))
        self._yaw = world.robots[self.spec.id].state.yaw

    def close(self) -> None:
        for dev in (self.roboclaw, self.rplidar, self.gps):
            if dev is not None:
                dev.close()


def bindings_for(scenario: Scenario, directory: str | Path | None, rover_urls: dict[str, str],
                 signing_key: bytes | None = None) -> dict:
    """A binding for each robot of the scenario presented as hardware (none without ``directory``
    for the parts, or without a URL for a rover: those robots stay on the bus)."""
    o = scenario.world.origin
    frame = LocalFrame(o.lat_deg, o.lon_deg, o.alt_m)
    out = {}
    for k, spec in enumerate(scenario.robots):
        hw = spec.hardware
        if hw is None:
            continue
        if hw.kind == "mavlink_rover" and spec.id in rover_urls:
            out[spec.id] = RoverBinding(spec, frame, rover_urls[spec.id], ROVER_SYSID_BASE + k, signing_key)
        elif hw.kind == "parts" and directory is not None:
            Path(directory).mkdir(parents=True, exist_ok=True)
            out[spec.id] = PartsBinding(spec, frame, directory)
    return out
