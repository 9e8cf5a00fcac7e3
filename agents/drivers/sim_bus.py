"""The ``sim`` driver: a simulated robot reached over the bus (``fleet/<f>/sim/robot/<id>/...``).

It sees the simulator exactly as a hardware driver sees its boards: sensor messages in,
velocity commands with a deadline out.
"""
from __future__ import annotations

from agents.transport.bus import Bus
from agents.agent.readings import SensorReadings
from agents.drivers.driver import register_driver
from agents.wire.keys import FleetKeys
from agents.wire.messages import GpsFix, LidarScan, Odometry, VelocityCommand


class SimBusDriver:
    def __init__(self, bus: Bus, robot_id: str):
        self._bus = bus
        self._keys = FleetKeys(bus.cfg.fleet)
        self._robot_id = robot_id
        self._odom = bus.inbox(self._keys.sim_sensor(robot_id, "odom"), Odometry)
        self._gps = bus.inbox(self._keys.sim_sensor(robot_id, "gps"), GpsFix)
        self._scan = bus.inbox(self._keys.sim_sensor(robot_id, "scan"), LidarScan, capacity=2)

    def read(self) -> SensorReadings:
        scans = self._scan.drain()
        return SensorReadings(
            odometry=sorted((m for _, m in self._odom.drain()), key=lambda m: m.stamp_s),
            gps=sorted((m for _, m in self._gps.drain()), key=lambda m: m.stamp_s),
            scan=scans[-1][1] if scans else None,
        )

    def set_velocity(self, cmd: VelocityCommand) -> None:
        self._bus.publish(self._keys.sim_cmd_vel(self._robot_id), cmd, reliable=True)

    def close(self) -> None:
        pass


@register_driver("sim")
def make_sim_bus_driver(bus: Bus, robot_id: str) -> SimBusDriver:
    return SimBusDriver(bus, robot_id)
