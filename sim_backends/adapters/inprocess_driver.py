"""A `RobotDriver` bound directly to a `SimWorld` robot, for the in-process runtime (no bus)."""
from __future__ import annotations

from agents.agent.readings import SensorReadings
from agents.wire.messages import GpsFix, LidarScan, Odometry, VelocityCommand, WireModel
from sim_backends.world import SimWorld


class InProcessDriver:
    def __init__(self, world: SimWorld, robot_id: str):
        if robot_id not in world.robots:
            raise ValueError(f"robot {robot_id!r} is not in the scenario; known: {', '.join(world.robots)}")
        self._world = world
        self._robot_id = robot_id
        self._pending = SensorReadings()

    def deliver(self, sensor: str, msg: WireModel) -> None:
        """Called by the runtime with each sensor message the world produced for this robot."""
        if isinstance(msg, Odometry):
            self._pending.odometry.append(msg)
        elif isinstance(msg, GpsFix):
            self._pending.gps.append(msg)
        elif isinstance(msg, LidarScan):
            self._pending.scan = msg

    def read(self) -> SensorReadings:
        out, self._pending = self._pending, SensorReadings()
        return out

    def set_velocity(self, cmd: VelocityCommand) -> None:
        self._world.set_velocity(cmd)

    def reclaim(self) -> None:
        pass

    def close(self) -> None:
        pass
