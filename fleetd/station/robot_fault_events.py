"""The station's event kinds for a robot's driver faults: out of the group, back, a rejoin refused
(registered with the rest in `fleetd.station.events`; docs/hardware.md)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from fleetd.station.events import Event


@dataclass(frozen=True)
class RobotFaulted(Event):
    """A robot's driver reports a fault (a device gone, bad data, a vehicle failsafe, someone else
    took the vehicle): the robot is out of the group until the operator asks it back."""

    kind: ClassVar[str] = "robot_faulted"
    level: ClassVar[str] = "warning"
    robot_id: str
    fault: str

    def summary(self) -> str:
        return (f"robot {self.robot_id} out of the group: {self.fault} (POST /api/v1/robots/{self.robot_id}/rejoin "
                f"once it is mended)")


@dataclass(frozen=True)
class RobotRejoined(Event):
    kind: ClassVar[str] = "robot_rejoined"
    robot_id: str
    by: str            # "operator", or "before the mission" (a start-up fault that cleared by itself)

    def summary(self) -> str:
        return f"robot {self.robot_id} back in the group ({self.by})"


@dataclass(frozen=True)
class RejoinRefused(Event):
    """The operator asked a robot back, and its driver still reports a fault."""

    kind: ClassVar[str] = "rejoin_refused"
    level: ClassVar[str] = "warning"
    robot_id: str
    fault: str

    def summary(self) -> str:
        return f"robot {self.robot_id} cannot rejoin yet: {self.fault}"
