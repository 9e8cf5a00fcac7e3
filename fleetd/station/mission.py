"""`Mission`: the operator's queue of goal points and how far the leader got along it."""
from __future__ import annotations

from dataclasses import dataclass, field

Point = tuple[float, float]


@dataclass
class Mission:
    goals: list[Point] = field(default_factory=list)
    index: int = 0               # the goal the leader is heading for
    reached: list[float] = field(default_factory=list)   # stamps at which goals were reached

    def set_goals(self, goals: list[Point]) -> None:
        self.goals = list(goals)
        self.index = 0
        self.reached = []

    def append_goals(self, goals: list[Point]) -> None:
        self.goals.extend(goals)

    @property
    def current(self) -> Point | None:
        return self.goals[self.index] if self.index < len(self.goals) else None

    @property
    def remaining(self) -> int:
        return len(self.goals) - self.index

    @property
    def on_last_goal(self) -> bool:
        return self.index == len(self.goals) - 1

    def advance(self, stamp_s: float) -> None:
        self.reached.append(stamp_s)
        self.index += 1
