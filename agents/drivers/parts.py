"""The ``parts`` driver: a robot board with one driver per device (``[driver.parts]``).

* ``motor``: a RoboClaw (`agents.drivers.roboclaw`): velocity out, wheel odometry and the
  battery in;
* ``gps`` (optional): gpsd (`agents.drivers.gpsd`); without it the encoders, and the
  station's camera and SLAM fixes, localise the robot;
* ``lidar`` (optional): an RPLIDAR (`agents.drivers.rplidar`).

Each device runs on its own thread; a fault of any of them is the robot's (the agent holds
it and reports the first one), latched until the operator's rejoin (`reclaim`).
"""
from __future__ import annotations

import logging

from agents.agent.readings import SensorReadings
from agents.config.drivers import PartsConfig
from agents.drivers.device_loop import DeviceLoop
from agents.drivers.driver import DriverContext, register_driver
from agents.drivers.gpsd import GpsdReceiver
from agents.drivers.roboclaw import RoboClawMotor
from agents.drivers.rplidar import RplidarScanner
from agents.wire.messages import VelocityCommand

log = logging.getLogger(__name__)


class PartsDriver:
    def __init__(self, ctx: DriverContext):
        cfg: PartsConfig = ctx.cfg.driver.parts
        rid = ctx.robot_id
        self.motor = RoboClawMotor(cfg.motor, ctx.clock, rid)
        self.gps = GpsdReceiver(cfg.gps, ctx.cfg.origin, ctx.clock, rid) if cfg.gps is not None else None
        self.lidar = RplidarScanner(cfg.lidar, ctx.clock, rid) if cfg.lidar is not None else None
        self.devices: list[DeviceLoop] = [d for d in (self.motor, self.gps, self.lidar) if d is not None]
        for device in self.devices:
            device.start()

    def read(self) -> SensorReadings:
        faults = [t for d in self.devices if (t := d.fault.text)]
        return SensorReadings(
            odometry=self.motor.drain(),
            gps=self.gps.drain() if self.gps is not None else [],
            scan=self.lidar.latest() if self.lidar is not None else None,
            fault="; ".join(faults) or None,
            battery_v=self.motor.battery_v,
        )

    def set_velocity(self, cmd: VelocityCommand) -> None:
        self.motor.command(cmd)

    def reclaim(self) -> None:
        for device in self.devices:
            if not device.fault.reclaim():
                log.warning("rejoin refused for now: %s", device.fault.text)

    def close(self) -> None:
        for device in self.devices:
            device.stop()


@register_driver("parts")
def make_parts_driver(ctx: DriverContext) -> PartsDriver:
    return PartsDriver(ctx)
