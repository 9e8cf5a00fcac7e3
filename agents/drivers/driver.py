"""`RobotDriver`: the agent's one door to its robot's hardware (sensors out, velocity in).

Implementations: ``sim`` (`agents.drivers.sim_bus`, the simulated robot over the bus, seen
exactly as hardware would be) and, in the in-process runtime, a driver bound directly to
the simulated world.  Real motor boards and lidars plug in here under new names.
"""
from __future__ import annotations

from typing import Callable, Protocol

from agents.agent.readings import SensorReadings
from agents.wire.messages import VelocityCommand


class RobotDriver(Protocol):
    def read(self) -> SensorReadings: ...

    def set_velocity(self, cmd: VelocityCommand) -> None:
        """Command a body velocity; the hardware must stop by itself after ``cmd.deadline_s``."""
        ...

    def close(self) -> None: ...


DRIVERS: dict[str, Callable[..., RobotDriver]] = {}


def register_driver(name: str) -> Callable[[Callable[..., RobotDriver]], Callable[..., RobotDriver]]:
    def deco(factory: Callable[..., RobotDriver]) -> Callable[..., RobotDriver]:
        DRIVERS[name] = factory
        return factory
    return deco


def driver_factory(name: str) -> Callable[..., RobotDriver]:
    import agents.drivers  # noqa: F401  (registers the built-in drivers)

    try:
        return DRIVERS[name]
    except KeyError:
        raise ValueError(f"unknown driver {name!r}; known: {', '.join(sorted(DRIVERS))}") from None
