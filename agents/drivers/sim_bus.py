"""The ``sim`` driver: a simulated robot reached over the bus (``fleet/<f>/sim/robot/<id>/...``).

It sees the simulator exactly as a hardware driver sees its boards: sensor messages in,
velocity commands with a deadline out.
"""
from __future__ import annotations

import threading

from agents.bus import Bus
from agents.driver import SensorReadings, register_driver
from agents.wire.keys import FleetKeys
from agents.wire.messages import GpsFix, LidarScan, Odometry, VelocityCommand


class SimBusDriver:
    def __init__(self, bus: Bus, robot_id: str):
        self._bus = bus
        self._keys = FleetKeys(bus.cfg.fleet)
        self._robot_id = robot_id
        self._lock = threading.Lock()
        self._pending = SensorReadings()
        bus.subscribe(self._keys.sim_sensor(robot_id, "odom"), Odometry, self._on_odom)
        bus.subscribe(self._keys.sim_sensor(robot_id, "gps"), GpsFix, self._on_gps)
        bus.subscribe(self._keys.sim_sensor(robot_id, "scan"), LidarScan, self._on_scan)

    def _on_odom(self, _key: str, msg: Odometry) -> None:
        with self._lock:
            self._pending.odometry.append(msg)

    def _on_gps(self, _key: str, msg: GpsFix) -> None:
        with self._lock:
            self._pending.gps.append(msg)

    def _on_scan(self, _key: str, msg: LidarScan) -> None:
        with self._lock:
            self._pending.scan = msg

    def read(self) -> SensorReadings:
        with self._lock:
            out, self._pending = self._pending, SensorReadings()
        out.odometry.sort(key=lambda m: m.stamp_s)
        out.gps.sort(key=lambda m: m.stamp_s)
        return out

    def set_velocity(self, cmd: VelocityCommand) -> None:
        self._bus.publish(self._keys.sim_cmd_vel(self._robot_id), cmd, reliable=True)

    def close(self) -> None:
        pass


@register_driver("sim")
def make_sim_bus_driver(bus: Bus, robot_id: str) -> SimBusDriver:
    return SimBusDriver(bus, robot_id)
