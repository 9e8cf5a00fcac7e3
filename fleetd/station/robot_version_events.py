"""The station's event kinds for the robots' builds (registered with the rest in
`fleetd.station.events`; `fleetd.station.robot_versions`, docs/deploy.md)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from fleetd.station.events import Event


@dataclass(frozen=True)
class RobotVersionDiffers(Event):
    kind: ClassVar[str] = "robot_version_differs"
    level: ClassVar[str] = "warning"
    robot_id: str
    version: str
    station_version: str

    def summary(self) -> str:
        return (f"robot {self.robot_id} runs fleetd {self.version}, the station {self.station_version} "
                f"(same wire schema: it works; deploy the station's version to it: docs/deploy.md)")


@dataclass(frozen=True)
class RobotIncompatible(Event):
    kind: ClassVar[str] = "robot_incompatible"
    level: ClassVar[str] = "warning"
    robot_id: str
    version: str
    wire_schema: int
    station_version: str
    station_schema: int

    def summary(self) -> str:
        return (f"robot {self.robot_id} refused: it runs fleetd {self.version} on wire schema {self.wire_schema}, the "
                f"station fleetd {self.station_version} on schema {self.station_schema}; deploy a compatible "
                f"version to it (fleetd deploy, or --rollback)")
