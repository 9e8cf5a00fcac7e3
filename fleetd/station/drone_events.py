"""The drone's kinds of station event: its mode and behaviour, their steps and failures, telemetry problems.

Recorded by the runtime from what `fleetd.runtime.drone_supervisor` and the MAVLink link
report; `fleetd.station.events` registers them with every other kind.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from fleetd.station.events import Event


@dataclass(frozen=True)
class DroneModeChanged(Event):
    kind: ClassVar[str] = "drone_mode"
    link: str
    mode: str | None
    armed: bool | None
    behaviour: str
    phase: str = ""          # of the behaviour: waiting_for_vehicle, taking_off, flying, returning, landing, failed

    def summary(self) -> str:
        phase = f" ({self.phase})" if self.phase else ""
        return (f"drone link {self.link}, mode {self.mode}, {'armed' if self.armed else 'disarmed'}, "
                f"{self.behaviour}{phase}")


@dataclass(frozen=True)
class DroneBehaviourFailed(Event):
    """A drone behaviour could not be done (the vehicle was never ready, disarmed on the ground,
    did not climb, refused a step); ``reason`` says why, with the vehicle's own words."""

    kind: ClassVar[str] = "drone_failed"
    level: ClassVar[str] = "warning"
    behaviour: str
    reason: str

    def summary(self) -> str:
        return f"drone {self.behaviour} failed: {self.reason}"


@dataclass(frozen=True)
class DroneProgress(Event):
    """A step of a drone behaviour: airborne, the survey's lanes flown, landed and disarmed, home moved."""

    kind: ClassVar[str] = "drone_progress"
    behaviour: str
    what: str

    def summary(self) -> str:
        return f"drone {self.behaviour}: {self.what}"


@dataclass(frozen=True)
class DroneTelemetryProblem(Event):
    """Telemetry fleetd asked for and does not get, or a vehicle setting that leaves it unsafe
    (FS_GCS_ENABLE = 0: no failsafe when the station goes away)."""

    kind: ClassVar[str] = "drone_telemetry"
    level: ClassVar[str] = "warning"
    what: str

    def summary(self) -> str:
        return f"drone: {self.what}"
