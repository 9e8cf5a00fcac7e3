"""The ``[driver]`` table of the agent's config: which driver runs the robot, and its devices.

Documented with wiring and examples in docs/hardware.md.  ``name`` picks the driver; the
table of the same name configures it (``[driver.mavlink]``, ``[driver.parts]``).
"""
from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from agents.config.loading import FrozenConfig


class GeoOrigin(FrozenConfig):
    """The geodetic point at the fleet's local ENU origin (WGS84), the station's ``map.origin``."""

    lat_deg: float = Field(gt=-90, lt=90)
    lon_deg: float = Field(ge=-180, le=180)
    alt_m: float = 0.0


class MountPose(FrozenConfig):
    """Where a sensor sits on the robot: its origin in the base frame (x forward, y left, m) and
    its zero direction (rad, counter-clockwise from the robot's forward axis)."""

    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = Field(default=0.0, ge=-2 * math.pi, le=2 * math.pi)


class RoboClawConfig(FrozenConfig):
    """A Basicmicro RoboClaw in packet-serial mode driving a differential base (M1 one side, M2 the other)."""

    kind: Literal["roboclaw"] = "roboclaw"
    port: str = Field(min_length=1, description="serial device, e.g. /dev/ttyACM0 (USB) or /dev/serial0 (UART)")
    baud: int = Field(default=38400, gt=0)
    address: int = Field(default=0x80, ge=0x80, le=0x87)
    # Wheel geometry: encoder counts per wheel revolution (after the gearbox), wheel diameter,
    # and the distance between the two wheels' contact lines.
    counts_per_rev: float = Field(gt=0)
    wheel_diameter_m: float = Field(gt=0)
    track_m: float = Field(gt=0)
    m1_side: Literal["left", "right"] = "left"
    # -1 where a motor's wiring or encoder counts backwards for forward motion.
    m1_sign: Literal[-1, 1] = 1
    m2_sign: Literal[-1, 1] = 1
    # The wheels' acceleration when driving, and when halted (VelocityCommand.brake), m/s^2.
    accel_mps2: float = Field(default=1.5, gt=0)
    brake_mps2: float = Field(default=4.0, gt=0)
    # The controller's own serial timeout (its "Serial Timeout" setting, 0.1 s steps): with no
    # packet for this long it stops both motors, so a dead agent cannot leave the robot driving.
    serial_timeout_s: float = Field(default=0.5, ge=0.1, le=25.5)
    # The exchange rate with the controller: the agent's loop rate is enough (odometry per tick).
    poll_hz: float = Field(default=25.0, gt=0, le=200)
    reply_timeout_s: float = Field(default=0.03, gt=0, le=1.0)
    # Consecutive failed exchanges (bad CRC, no reply) before the controller counts as faulty.
    max_failures: int = Field(default=3, ge=1)


class GpsdConfig(FrozenConfig):
    """A GNSS receiver through gpsd (the daemon on the board), read over its JSON protocol."""

    kind: Literal["gpsd"] = "gpsd"
    host: str = "127.0.0.1"
    port: int = Field(default=2947, gt=0, lt=65536)
    device: str | None = Field(default=None, description="only this receiver's reports (gpsd's device path)")
    # The least fix used: 2 (2D) or 3 (3D).  A 2D fix's variance is multiplied by mode2_inflation.
    min_mode: Literal[2, 3] = 3
    mode2_inflation: float = Field(default=4.0, ge=1)
    # The receiver's error estimate (gpsd's epx/epy, 95 %) -> 1 sigma; and when it reports none.
    confidence_sigmas: float = Field(default=2.0, gt=0)
    fallback_std_m: float = Field(default=2.5, gt=0)
    min_std_m: float = Field(default=0.02, gt=0)


class RplidarConfig(FrozenConfig):
    """A Slamtec RPLIDAR A1/A2 on a serial port (standard scan mode)."""

    kind: Literal["rplidar"] = "rplidar"
    port: str = Field(min_length=1)
    baud: int = Field(default=115200, gt=0)
    mount: MountPose = MountPose()
    # The wire scan's beams over the full turn, and the ranges kept (m).
    beams: int = Field(default=360, ge=8, le=4096)
    range_min_m: float = Field(default=0.15, ge=0)
    range_max_m: float = Field(default=12.0, gt=0)
    # How the motor is started: "dtr" (A1 on Slamtec's USB adapter: DTR low runs it), "pwm"
    # (A2/A3: the SET_MOTOR_PWM command), or "none" (always spinning).
    motor: Literal["dtr", "pwm", "none"] = "dtr"
    motor_pwm: int = Field(default=660, ge=0, le=1023)
    # No complete revolution for this long -> the lidar counts as faulty.
    stale_after_s: float = Field(default=1.0, gt=0)


class PartsConfig(FrozenConfig):
    """A robot built from parts: one driver per device.  Without ``gps`` the wheel encoders
    (and the station's camera and SLAM fixes) localise the robot alone."""

    motor: RoboClawConfig
    gps: GpsdConfig | None = None
    lidar: RplidarConfig | None = None


class MavlinkDriverConfig(FrozenConfig):
    """A base run by an ArduPilot Rover flight controller (docs/hardware.md)."""

    url: str = Field(min_length=1, description="pymavlink URL: /dev/ttyACM0 (with baud), udpin:0.0.0.0:14550, "
                                                 "udpout:HOST:PORT, tcp:HOST:PORT")
    baud: int = Field(default=115200, gt=0)
    target_system: int = Field(default=1, ge=1, le=255)
    # This agent's own MAVLink identity: the vehicle's GCS failsafe hears heartbeats only from
    # its SYSID_MYGCS (255 by default), so the agent speaks as that system, from the companion
    # computer's component.
    source_system: int = Field(default=255, ge=1, le=255)
    source_component: int = Field(default=191, ge=1, le=255)   # MAV_COMP_ID_ONBOARD_COMPUTER
    # Arm the vehicle when it is ready (false: the operator arms it, e.g. by RC, and the driver waits).
    arm: bool = True
    signing_key_file: str | None = None
    # Streams asked for (message -> Hz) with MAV_CMD_SET_MESSAGE_INTERVAL, at every (re)connection.
    streams: dict[str, float] = {"LOCAL_POSITION_NED": 25.0, "ATTITUDE": 25.0, "GPS_RAW_INT": 5.0,
                                 "GLOBAL_POSITION_INT": 5.0, "SYS_STATUS": 1.0, "EKF_STATUS_REPORT": 1.0}
    heartbeat_hz: float = Field(default=2.0, gt=0)
    # Velocity targets go out at this rate while commands are live (Rover stops GUIDED velocity
    # targets older than 3 s by itself); zero velocity goes out when the agent's command expires.
    command_hz: float = Field(default=20.0, gt=0, le=100)
    # No heartbeat (or no odometry stream) for this long -> the vehicle counts as lost.
    link_timeout_s: float = Field(default=1.5, gt=0)
    ready_timeout_s: float = Field(default=60.0, gt=0)
    # A GPS_RAW_INT without h_acc: its HDOP times this (m) is the 1-sigma error.
    uere_m: float = Field(default=2.5, gt=0)

    @field_validator("streams")
    @classmethod
    def _known_messages(cls, streams: dict[str, float]) -> dict[str, float]:
        from agents.drivers.mavlink_io import mav

        for name, hz in streams.items():
            if not hasattr(mav, f"MAVLINK_MSG_ID_{name}"):
                raise ValueError(f"unknown MAVLink message {name!r}")
            if not hz > 0:
                raise ValueError(f"{name}: rate must be > 0 Hz, not {hz}")
        return streams


class DriverConfig(FrozenConfig):
    name: str = "sim"
    mavlink: MavlinkDriverConfig | None = None
    parts: PartsConfig | None = None

    @field_validator("name")
    @classmethod
    def _known_driver(cls, name: str) -> str:
        from agents.drivers.driver import DRIVERS, driver_factory

        try:
            driver_factory(name)
        except ValueError:
            raise ValueError(f"unknown driver {name!r}; known: {', '.join(sorted(DRIVERS))}") from None
        return name

    @model_validator(mode="after")
    def _has_its_table(self) -> "DriverConfig":
        if self.name in ("mavlink", "parts") and getattr(self, self.name) is None:
            raise ValueError(f"driver {self.name!r} needs its table [driver.{self.name}] (docs/hardware.md)")
        return self

    @property
    def uses_gnss(self) -> bool:
        """Whether the driver converts geodetic positions (and so needs the fleet's origin)."""
        return self.name == "mavlink" or (self.name == "parts" and self.parts is not None and self.parts.gps is not None)
