"""`RobotDriver`: the agent's one door to its robot's hardware (sensors out, velocity in).

Implementations, chosen by ``[driver] name`` in the agent's config (docs/hardware.md):

* ``sim`` (`agents.drivers.sim_bus`): the simulated robot over the bus, seen exactly as
  hardware would be;
* ``mavlink`` (`agents.drivers.mavlink_rover`): a base run by an ArduPilot Rover flight
  controller over MAVLink 2;
* ``parts`` (`agents.drivers.parts`): a board with one driver per device: a RoboClaw motor
  controller, gpsd, an RPLIDAR, optionally a serial IMU;
* and, in the in-process runtime, a driver bound directly to the simulated world.

A driver does its device I/O on its own threads: ``read`` and ``set_velocity`` only hand
over what is ready and never block the agent's loop.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Protocol

from agents.agent.readings import SensorReadings
from agents.wire.messages import VelocityCommand

if TYPE_CHECKING:
    from agents.config import AgentConfig
    from agents.runtime.clock import Clock
    from agents.transport.bus import Bus


class RobotDriver(Protocol):
    def read(self) -> SensorReadings:
        """What arrived since the last read, and the driver's fault now (``SensorReadings.fault``)."""
        ...

    def set_velocity(self, cmd: VelocityCommand) -> None:
        """Command a body velocity; the hardware must stop by itself after ``cmd.deadline_s``."""
        ...

    def reclaim(self) -> None:
        """The operator asked the robot back after a fault: take the devices again (reopen a port,
        set the vehicle's mode and arm it again).  Never called while the robot may move."""
        ...

    def close(self) -> None:
        """Stop the robot and let the devices go."""
        ...


@dataclass(frozen=True)
class DriverContext:
    """What a driver is made from: the agent's config (``cfg.driver`` is its own table), the
    bus (only the ``sim`` driver talks over it) and the fleet clock its readings are stamped on."""

    cfg: "AgentConfig"
    bus: "Bus | None"
    clock: "Clock"

    @property
    def robot_id(self) -> str:
        return self.cfg.robot_id


DRIVERS: dict[str, Callable[[DriverContext], RobotDriver]] = {}


def register_driver(name: str) -> Callable[[Callable[[DriverContext], RobotDriver]], Callable[[DriverContext], RobotDriver]]:
    def deco(factory: Callable[[DriverContext], RobotDriver]) -> Callable[[DriverContext], RobotDriver]:
        DRIVERS[name] = factory
        return factory
    return deco


def driver_factory(name: str) -> Callable[[DriverContext], RobotDriver]:
    import agents.drivers  # noqa: F401  (registers the built-in drivers)

    try:
        return DRIVERS[name]
    except KeyError:
        raise ValueError(f"unknown driver {name!r}; known: {', '.join(sorted(DRIVERS))}") from None
