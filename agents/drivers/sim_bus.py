"""The ``sim`` driver: a simulated robot reached over the bus (``fleet/<f>/sim/robot/<id>/...``).

It sees the simulator as a hardware driver sees its boards: sensor messages in (each clock
period's odometry and GPS in one `SensorBatch`, and the scans), velocity commands with a
deadline out.  The simulator silent for ``silent_s`` (wall time,
``SILENT_S`` by default: longer than a simulator's restart, which the agent handles by its
clock's epoch) is the device gone: a fault, latched until the operator's rejoin like any
device's.
"""
from __future__ import annotations

import time

from agents.agent.readings import SensorReadings
from agents.drivers.device_loop import FaultLatch
from agents.drivers.driver import DriverContext, register_driver
from agents.transport.bus import Bus
from agents.wire.keys import FleetKeys
from agents.wire.messages import LidarScan, SensorBatch, VelocityCommand

SILENT_S = 10.0


class SimBusDriver:
    def __init__(self, bus: Bus, robot_id: str, wall=time.monotonic, silent_s: float = SILENT_S):
        self._bus = bus
        self._keys = FleetKeys(bus.cfg.fleet)
        self._robot_id = robot_id
        self._wall = wall
        self.silent_s = silent_s
        self.fault = FaultLatch("simulator")
        self._heard_at: float | None = None
        self._sensors = bus.inbox(self._keys.sim_sensor(robot_id, "sensors"), SensorBatch, capacity=32)
        self._scan = bus.inbox(self._keys.sim_sensor(robot_id, "scan"), LidarScan, capacity=2)

    def read(self) -> SensorReadings:
        scans = self._scan.drain()
        batches = []
        for key, batch in self._sensors.drain():
            if batch.robot_id != self._robot_id:
                self._bus.drops.count(key, "wrong_robot", f"robot_id {batch.robot_id!r} does not match its key")
            else:
                batches.append(batch)
        odometry = sorted((o for b in batches for o in b.odometry), key=lambda m: m.stamp_s)
        now = self._wall()
        if odometry:
            self._heard_at = now
            self.fault.clear()
        elif self._heard_at is not None and now - self._heard_at > self.silent_s:
            self.fault.set(f"silent for {now - self._heard_at:.1f} s (the simulator is gone)")
        return SensorReadings(
            odometry=odometry,
            gps=sorted((g for b in batches for g in b.gps), key=lambda m: m.stamp_s),
            scan=scans[-1][1] if scans else None,
            fault=self.fault.text,
        )

    def set_velocity(self, cmd: VelocityCommand) -> None:
        if self.fault.text:                  # latched: nothing moves until the operator's rejoin
            cmd = cmd.model_copy(update={"v_mps": 0.0, "omega_radps": 0.0, "brake": True})
        self._bus.publish(self._keys.sim_cmd_vel(self._robot_id), cmd, reliable=True)

    def reclaim(self) -> None:
        self.fault.reclaim()

    def close(self) -> None:
        pass


@register_driver("sim")
def make_sim_bus_driver(ctx: DriverContext) -> SimBusDriver:
    return SimBusDriver(ctx.bus, ctx.robot_id)
