"""`Fleet`: which robots exist, which are online, their roles and last reported state.

Presence comes from the bus's liveliness tokens (the runtime passes it in); states from the
robots' reports.  It records a robot joining, being lost and coming back, and a robot
reporting that it stopped itself (its watchdog, an e-stop, a driver fault) and moving again.
A robot whose driver reports a fault (`RobotState.fault`) is benched: out of the group (not
`active`) until the operator asks it back and it reports no fault (`rejoined`); it stays in
``positions`` (the others keep clear of it).

With a membership (``fleet.robots`` in the station's config) only its robots are admitted, with
its roles: a robot id not in it is refused, counted and reported once (`RobotRefused`), never
listed, and no robot becomes the leader by claiming it.  A robot gone from the bus for
``forget_after_s`` drops out of the registry (`expire`), so ids that came and went do not pile up.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from agents.wire.messages import HaltReason, RobotRole, RobotState
from fleetd.station.events import (EventLog, RobotBack, RobotFaulted, RobotJoined, RobotLost, RobotRefused,
                                   WatchdogClear, WatchdogStop)

Point = tuple[float, float]
REFUSED_IDS_KEPT = 100          # ids reported as refused, at most (beyond, only counted)


@dataclass
class RobotRecord:
    robot_id: str
    online: bool = False
    state: RobotState | None = None
    last_seen_s: float | None = None
    went_offline_s: float | None = None
    configured_role: RobotRole | None = None     # the membership's; None when it is open
    # The driver fault that took it out of the group (None: in it), and when the operator last
    # asked it back (RejoinRequest sent; None: not asked since).
    benched: str | None = None
    rejoin_asked_s: float | None = None
    # Why its build is refused (another wire schema, `AgentBuilds`); None: compatible or not known yet.
    incompatible: str | None = None

    @property
    def role(self) -> RobotRole | None:
        if self.configured_role is not None:
            return self.configured_role
        return self.state.role if self.state else None

    @property
    def xy(self) -> Point:
        """Where it last reported itself (world m); only for a robot with a state."""
        return self.state.pose.x_m, self.state.pose.y_m


class Fleet:
    def __init__(self, events: EventLog, members: dict[str, RobotRole] | None = None,
                 forget_after_s: float = 60.0) -> None:
        """``members``: robot id -> role (None: any robot, with the role it reports)."""
        self.robots: dict[str, RobotRecord] = {}
        self._events = events
        self._members = members
        self.forget_after_s = forget_after_s
        self.refused = 0                         # messages from robots not in the membership
        self._refused_ids: set[str] = set()

    def _admitted(self, robot_id: str, now: float) -> bool:
        if self._members is None or robot_id in self._members:
            return True
        self.refused += 1
        if robot_id not in self._refused_ids and len(self._refused_ids) < REFUSED_IDS_KEPT:
            self._refused_ids.add(robot_id)
            self._events.record(RobotRefused(robot_id), now)
        return False

    def _record(self, robot_id: str) -> RobotRecord:
        rec = self.robots.get(robot_id)
        if rec is None:
            role = self._members.get(robot_id) if self._members is not None else None
            rec = self.robots[robot_id] = RobotRecord(robot_id, configured_role=role)
        return rec

    def known(self, robot_id: str, now: float) -> RobotRecord | None:
        """The record of an admitted robot (made if new); None for one the membership refuses."""
        return self._record(robot_id) if self._admitted(robot_id, now) else None

    def expire(self, now: float) -> None:
        """Drop the robots off the bus for ``forget_after_s`` (or never on it and silent that long)."""
        def heard_s(r: RobotRecord) -> float:
            return max((t for t in (r.went_offline_s, r.last_seen_s) if t is not None), default=-math.inf)
        for rid in [r.robot_id for r in self.robots.values()
                    if not r.online and now - heard_s(r) > self.forget_after_s]:
            del self.robots[rid]

    def on_presence(self, robot_id: str, online: bool, now: float) -> None:
        if not self._admitted(robot_id, now):
            return
        known = robot_id in self.robots
        rec = self._record(robot_id)
        if rec.online and not online:
            rec.went_offline_s = now
            self._events.record(RobotLost(robot_id), now)
        elif online and not rec.online:
            if known and rec.went_offline_s is not None:
                self._events.record(RobotBack(robot_id, now - rec.went_offline_s), now)
            else:
                self._events.record(RobotJoined(robot_id), now)
        rec.online = online

    def on_state(self, state: RobotState, now: float) -> None:
        if not self._admitted(state.robot_id, now):
            return
        rec = self._record(state.robot_id)
        if rec.state is None or state.stamp_s >= rec.state.stamp_s:
            was = rec.state.halt if rec.state is not None else HaltReason.NONE
            if state.halt is not was:
                if state.halt is HaltReason.NONE:
                    self._events.record(WatchdogClear(state.robot_id, was.value), now)
                else:
                    self._events.record(WatchdogStop(state.robot_id, state.halt.value), now)
            rec.state = state
            rec.last_seen_s = now
            if state.fault and rec.benched is None:
                rec.benched = state.fault
                self._events.record(RobotFaulted(state.robot_id, state.fault), now)

    def active(self) -> list[RobotRecord]:
        """Online robots in the group (not benched, not refused for their build) that have reported a
        state, sorted by id."""
        return sorted((r for r in self.robots.values()
                       if r.online and r.state is not None and r.benched is None and r.incompatible is None),
                      key=lambda r: r.robot_id)

    def benched(self) -> list[RobotRecord]:
        """Robots out of the group for a driver fault."""
        return sorted((r for r in self.robots.values() if r.benched is not None), key=lambda r: r.robot_id)

    def parked(self) -> list[Point]:
        """Where the robots outside the group stand (world m): out for a fault, or lost (their agents
        hold them): the group keeps clear of them."""
        return [r.xy for r in self.robots.values() if r.state is not None and (r.benched is not None or not r.online)]

    def rejoined(self, robot_id: str) -> None:
        rec = self.robots[robot_id]
        rec.benched = rec.rejoin_asked_s = None

    def leader(self) -> RobotRecord | None:
        return next((r for r in self.active() if r.role is RobotRole.LEADER), None)

    def hand_over(self, new_leader: str) -> str | None:
        """Make ``new_leader`` the leader (the config's roles still say who may be: the station
        picks a robot with a lidar); the old leader becomes a follower.  Returns the old one."""
        old = next((r.robot_id for r in self.robots.values() if r.role is RobotRole.LEADER), None)
        if self._members is not None:        # a record made again later (expired, back) keeps the new roles
            self._members = {rid: RobotRole.FOLLOWER if role is RobotRole.LEADER else role
                             for rid, role in self._members.items()}
            self._members[new_leader] = RobotRole.LEADER
        for rec in self.robots.values():
            if rec.robot_id == new_leader:
                rec.configured_role = RobotRole.LEADER
            elif rec.role is RobotRole.LEADER:
                rec.configured_role = RobotRole.FOLLOWER
        return old

    def followers(self) -> list[RobotRecord]:
        return [r for r in self.active() if r.role is RobotRole.FOLLOWER]

    def all_reported(self) -> bool:
        """Every robot online has reported where it is."""
        return all(r.state is not None for r in self.robots.values() if r.online)

    def positions(self) -> list[Point]:
        """Where every robot that reported last said it was (world m), online or not."""
        return [r.xy for r in self.robots.values() if r.state is not None]
