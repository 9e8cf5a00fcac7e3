"""Mission metrics from ground truth: formation error, separation, goals, collisions."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from agents.geometry import Pose
from agents.wire.messages import SimTruth
from fleetd.formation.trail import Trail


@dataclass
class FormationErrorStats:
    """Distances (m) of each follower's true position from its slot around the leader's true pose:
    in ``frame`` "trail", along the leader's true trail since the group last formed (as the
    station places slots, `fleetd.formation.trail`), in "leader" rigid in the leader's frame."""

    frame: str = "trail"
    samples: int = 0
    total: float = 0.0
    squares: float = 0.0
    max: float = 0.0
    trail: Trail = field(default_factory=lambda: Trail(length_m=60.0))

    def formed(self, truth: SimTruth, leader_id: str, yaw_rad: float, length_m: float) -> None:
        """The group finished forming, facing ``yaw_rad``, ``length_m`` long: the trail restarts as
        that straight line behind the true leader (as the station's does behind its estimate)."""
        lp = next(r.pose for r in truth.robots if r.robot_id == leader_id)
        self.trail.reset_straight(Pose(lp.x_m, lp.y_m, yaw_rad), length_m)

    def add(self, truth: SimTruth, leader_id: str, offsets: dict[str, tuple[float, float]]) -> None:
        """``offsets``: each follower's slot in the leader's frame, as the station holds it."""
        poses = {r.robot_id: r.pose for r in truth.robots}
        lp = poses[leader_id]
        leader = Pose(lp.x_m, lp.y_m, lp.yaw_rad)
        self.trail.add(leader.x, leader.y)
        if self.frame == "trail":
            slots = {rid: (p.x, p.y) for rid, p in self.trail.place(leader, offsets).items()}
        else:
            slots = {rid: leader.compose(dx, dy) for rid, (dx, dy) in offsets.items()}
        for rid, (sx, sy) in slots.items():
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
    (``transitions``: (stamp s, target state) of each transition, oldest first)."""
    out: dict[str, float] = {}
    trs = list(transitions)
    for (t0, target), nxt in zip(trs, trs[1:] + [None]):
        end = nxt[0] if nxt is not None else t_end_s
        out[target] = round(out.get(target, 0.0) + max(0.0, end - t0), 3)
    return out


def occupancy_iou(occupied: np.ndarray, known: np.ndarray, truth: np.ndarray, tolerance_cells: int = 1) -> float | None:
    """How well a map's occupied cells agree with the true ones: intersection over union, judged
    where the map knows something (``known``, grown by the tolerance), a cell counting as right
    when it lies within ``tolerance_cells`` of the other side's (a lidar return falls in the cell
    just outside a wall as often as in the wall's).  True positives are the map's occupied cells
    near a true one; false positives the others; false negatives the true cells in the judged area
    with no occupied cell near them.  All three boolean grids share their cells.  None when there
    is nothing to judge (no occupied cell on either side)."""
    k = np.ones((2 * tolerance_cells + 1,) * 2, np.uint8)
    grow = (lambda m: cv2.dilate(m.astype(np.uint8), k) > 0) if tolerance_cells > 0 else (lambda m: m.astype(bool))
    judged = grow(known)
    truth = truth & judged
    tp = int(np.count_nonzero(occupied & grow(truth)))
    fp = int(np.count_nonzero(occupied)) - tp
    fn = int(np.count_nonzero(truth & ~grow(occupied)))
    return tp / (tp + fp + fn) if tp + fp + fn else None


def outline(cells: np.ndarray) -> np.ndarray:
    """The boundary cells of a filled mask (those with a 4-neighbour outside it): what a lidar can hit."""
    m = cells.astype(np.uint8)
    return (m > 0) & ~(cv2.erode(m, np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8), borderValue=0) > 0)
