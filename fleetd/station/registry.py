"""`FleetRegistry`: which robots exist, which are online, and their last reported state."""
from __future__ import annotations

from dataclasses import dataclass

from agents.wire.messages import RobotRole, RobotState


@dataclass
class RobotRecord:
    robot_id: str
    online: bool = False
    state: RobotState | None = None
    last_seen_s: float | None = None
    went_offline_s: float | None = None

    @property
    def role(self) -> RobotRole | None:
        return self.state.role if self.state else None


class FleetRegistry:
    def __init__(self) -> None:
        self.robots: dict[str, RobotRecord] = {}

    def _record(self, robot_id: str) -> RobotRecord:
        rec = self.robots.get(robot_id)
        if rec is None:
            rec = self.robots[robot_id] = RobotRecord(robot_id)
        return rec

    def set_presence(self, robot_id: str, online: bool, now: float) -> None:
        rec = self._record(robot_id)
        if rec.online and not online:
            rec.went_offline_s = now
        rec.online = online

    def on_state(self, state: RobotState, now: float) -> None:
        rec = self._record(state.robot_id)
        if rec.state is None or state.stamp_s >= rec.state.stamp_s:
            rec.state = state
            rec.last_seen_s = now

    def active(self) -> list[RobotRecord]:
        """Online robots that have reported a state, sorted by id."""
        return sorted((r for r in self.robots.values() if r.online and r.state is not None), key=lambda r: r.robot_id)

    def leader(self) -> RobotRecord | None:
        return next((r for r in self.active() if r.role is RobotRole.LEADER), None)

    def followers(self) -> list[RobotRecord]:
        return [r for r in self.active() if r.role is RobotRole.FOLLOWER]
