"""Mission metrics from ground truth: formation error, separation, goals, collisions."""
from __future__ import annotations

import math
from dataclasses import dataclass

from agents.geometry import Pose
from agents.wire.messages import SimTruth


@dataclass
class FormationErrorStats:
    """Distances (m) of each follower's true position from its slot around the leader's true pose."""

    samples: int = 0
    total: float = 0.0
    squares: float = 0.0
    max: float = 0.0

    def add(self, truth: SimTruth, leader_id: str, offsets: dict[str, tuple[float, float]]) -> None:
        """``offsets``: each follower's slot in the leader's frame, as the station holds it."""
        poses = {r.robot_id: r.pose for r in truth.robots}
        lp = poses[leader_id]
        leader = Pose(lp.x_m, lp.y_m, lp.yaw_rad)
        for rid, (dx, dy) in offsets.items():
            sx, sy = leader.compose(dx, dy)
            e = math.hypot(poses[rid].x_m - sx, poses[rid].y_m - sy)
            self.samples += 1
            self.total += e
            self.squares += e * e
            self.max = max(self.max, e)

    @property
    def mean(self) -> float:
        return self.total / self.samples if self.samples else 0.0

    @property
    def rms(self) -> float:
        return math.sqrt(self.squares / self.samples) if self.samples else 0.0


def time_in_states(transitions, t_end_s: float, initial: str = "initial") -> dict[str, float]:
    """Seconds spent in each coordinator state from the first transition to ``t_end_s``
    (``transitions``: objects with ``stamp_s``, ``source`` and ``target`` states)."""
    out: dict[str, float] = {}
    trs = list(transitions)
    if not trs:
        return out
    for a, b in zip(trs, trs[1:] + [None]):
        end = b.stamp_s if b is not None else t_end_s
        out[a.target.value] = round(out.get(a.target.value, 0.0) + max(0.0, end - a.stamp_s), 3)
    return out
