"""`Bench`: robots out of the group for a driver fault, and the operator's rejoin (docs/hardware.md).

A robot whose driver reports a fault is benched by `Fleet` (`RobotRecord.benched`).  `Bench`
takes the operator's rejoin (a `RejoinRequest` for the robot's agent, whose driver takes the
device again) and, each station step, brings back a robot that reports no fault any more:
after the operator's rejoin (a report made after it), or before any mission, when a start-up
fault cleared by itself.  A rejoin still refused by the driver after ``REJOIN_WAIT_S`` is
logged.  Pure: times come in (fleet clock, s).
"""
from __future__ import annotations

from agents.wire.messages import RejoinRequest
from fleetd.coordinator import CoordinatorState as CS
from fleetd.station.coordination import CommandRefused
from fleetd.station.events import EventLog, RejoinRefused, RobotRejoined
from fleetd.station.fleet import Fleet

REJOIN_WAIT_S = 10.0     # s a robot asked back may take to report no fault before the refusal is logged


class Bench:
    def __init__(self, fleet: Fleet, events: EventLog):
        self.fleet = fleet
        self.events = events
        self._requests: list[RejoinRequest] = []      # asked for, to go out with the next step
        self._out: set[str] = set()                   # benched at the last review

    def ask_back(self, robot_id: str, now: float, epoch: int, state: CS) -> str:
        """The operator's rejoin: raises `CommandRefused` for a robot in the group or offline."""
        rec = self.fleet.robots[robot_id]
        if rec.benched is None:
            raise CommandRefused("rejoin", state, f"robot {robot_id} is in the group (no fault to come back from)")
        if not rec.online:
            raise CommandRefused("rejoin", state, f"robot {robot_id} is offline")
        rec.rejoin_asked_s = now
        self._requests.append(RejoinRequest(stamp_s=now, epoch=epoch, robot_id=robot_id))
        return f"asked {robot_id} back (out for: {rec.benched})"

    def take_requests(self) -> list[RejoinRequest]:
        out, self._requests = self._requests, []
        return out

    def review(self, now: float, state: CS) -> set[str]:
        """Bring back the robots whose fault is gone (as the module says); returns the robots whose
        place changed since the last review (went out or came back)."""
        for rec in self.fleet.benched():
            s = rec.state
            if s is None or not rec.online:
                continue
            asked = rec.rejoin_asked_s
            if not s.fault:
                if asked is not None and s.stamp_s > asked:
                    self.fleet.rejoined(rec.robot_id)
                    self.events.record(RobotRejoined(rec.robot_id, "operator"), now)
                elif asked is None and state is CS.INITIAL:
                    self.fleet.rejoined(rec.robot_id)
                    self.events.record(RobotRejoined(rec.robot_id, "before the mission"), now)
            elif asked is not None and now - asked > REJOIN_WAIT_S:
                rec.rejoin_asked_s = None
                self.events.record(RejoinRefused(rec.robot_id, s.fault), now)
        out_now = {r.robot_id for r in self.fleet.benched()}
        changed, self._out = out_now ^ self._out, out_now
        return changed
