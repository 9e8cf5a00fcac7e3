"""Which build each robot's agent runs (`AgentInfo`), beside the station's own.

Three cases, each reported once per build a robot announces:

* the same version as the station: nothing to say;
* another version on the same wire schema: it works; a warning (`robot_version_differs`),
  and the API and dashboard mark the robot, until the board is deployed again;
* another wire schema: the station cannot read its states; the robot is refused by name
  (`robot_incompatible`): out of the group and never commanded, until it runs a compatible
  build (`RobotRecord.incompatible`).
"""
from __future__ import annotations

from typing import Literal

from agents.wire.agent_info import AgentInfo
from agents.wire.messages import SCHEMA_VERSION
from fleetd.station.events import EventLog
from fleetd.station.fleet import Fleet
from fleetd.station.robot_version_events import RobotIncompatible, RobotVersionDiffers

VersionStatus = Literal["unknown", "same", "differs", "incompatible"]


class AgentBuilds:
    """The robots' builds, compared with the station's ``version`` (and wire ``SCHEMA_VERSION``)."""

    def __init__(self, fleet: Fleet, events: EventLog, version: str):
        self.version = version
        self._fleet = fleet
        self._events = events
        self.info: dict[str, AgentInfo] = {}

    def on_info(self, info: AgentInfo, now: float) -> None:
        rec = self._fleet.known(info.robot_id, now)
        if rec is None:
            return
        old = self.info.get(info.robot_id)
        self.info[info.robot_id] = info
        changed = old is None or (old.version, old.schema_) != (info.version, info.schema_)
        if info.schema_ != SCHEMA_VERSION:
            rec.incompatible = f"wire schema {info.schema_} (fleetd {info.version}); the station speaks {SCHEMA_VERSION}"
            if changed:
                self._events.record(RobotIncompatible(info.robot_id, info.version, info.schema_, self.version,
                                                      SCHEMA_VERSION), now)
            return
        rec.incompatible = None
        if changed and info.version != self.version:
            self._events.record(RobotVersionDiffers(info.robot_id, info.version, self.version), now)

    def status(self, robot_id: str) -> VersionStatus:
        info = self.info.get(robot_id)
        if info is None:
            return "unknown"
        if info.schema_ != SCHEMA_VERSION:
            return "incompatible"
        return "same" if info.version == self.version else "differs"
