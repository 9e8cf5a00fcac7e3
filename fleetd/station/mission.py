"""`Mission`: the operator's queue of goal points and how far the leader got along it.

It records goals added (with the unreached goals they replaced) and goals reached.  Whether a
goal can be reached at all is the route's to say (`fleetd.station.route`), before it is queued.
"""
from __future__ import annotations

from fleetd.station.events import EventLog, GoalReached, GoalsAdded

Point = tuple[float, float]


class Mission:
    def __init__(self, events: EventLog) -> None:
        self.goals: list[Point] = []
        self.index = 0                    # the goal the leader is heading for
        self.reached: list[float] = []    # stamps at which goals were reached
        self._events = events

    def set_goals(self, goals: list[Point], now: float, append: bool = False) -> tuple[Point, ...]:
        """Queue ``goals`` (replacing the unreached ones unless ``append``); returns what was replaced."""
        replaced = () if append else tuple(self.goals[self.index:])
        if append:
            self.goals.extend(goals)
        else:
            self.goals, self.index, self.reached = list(goals), 0, []
        self._events.record(GoalsAdded(tuple(goals), append, replaced), now)
        return replaced

    @property
    def current(self) -> Point | None:
        return self.goals[self.index] if self.index < len(self.goals) else None

    @property
    def remaining(self) -> int:
        return len(self.goals) - self.index

    @property
    def on_last_goal(self) -> bool:
        return self.index == len(self.goals) - 1

    def advance(self, now: float) -> None:
        """The leader reached the current goal."""
        goal = self.current
        self.reached.append(now)
        self.index += 1
        if goal is not None:
            self._events.record(GoalReached(self.index - 1, goal, self.remaining), now)
