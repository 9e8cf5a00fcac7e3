"""The leader's trail, and slots placed along it (the formation's path frame).

A slot at offset (dx, dy) in the leader's frame (x forward, y left, m) is, in the *leader*
frame, the rigid point ``leader.compose(dx, dy)``: a column 14 m long then swings its tail
by 14 m x sin(dyaw) whenever the leader's heading changes, which cuts corners and, through
a gap, puts the tail on the wall.  In the *trail* frame a slot behind the leader (dx < 0)
is the point ``-dx`` metres back along the path the leader drove, moved ``dy`` along that
point's left normal; so a column drives exactly where the leader drove, and a wedge's wings
keep their distance from that path through a bend.  Where a bend is so sharp for a slot's
lateral offset dy that the offset path would fold back on itself (|curvature x dy| near 1,
e.g. a turn on the spot at a waypoint), the slot blends to the rigid one.  Slots level with
or ahead of the leader (dx >= 0) are rigid, and an offset beyond the recorded trail extends
it straight.

The tangent at a trail point is the chord over ``tangent_m`` either side of it, so that the
noise of the leader's position estimate (a few cm over points ``step_m`` apart) does not
swing a wing slot ``dy`` metres out.

Pure: world frame, metres, radians.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from agents.geometry import Pose

FOLD_FROM, FOLD_TO = 0.3, 0.7   # |curvature x lateral offset| over which a slot blends to the rigid one


@dataclass(frozen=True)
class TrailSlot:
    x: float
    y: float
    yaw: float              # the direction of travel there (rad)
    curvature: float        # of the trail there (1/m, left positive)


class Trail:
    """The leader's positions, oldest first, at least ``step_m`` apart, at most ``length_m`` long."""

    def __init__(self, step_m: float = 0.25, length_m: float = 40.0, tangent_m: float = 1.0):
        self.step_m, self.tangent_m = step_m, tangent_m
        self.points: deque[tuple[float, float]] = deque(maxlen=max(2, int(length_m / step_m) + 1))

    def add(self, x: float, y: float) -> None:
        if not self.points or math.dist(self.points[-1], (x, y)) >= self.step_m:
            self.points.append((x, y))

    def reset_straight(self, pose: Pose, length_m: float) -> None:
        """Forget the trail: a straight one ``length_m`` long, ending at ``pose`` along its heading
        (a group just formed around ``pose`` stands on such a line)."""
        self.points.clear()
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        for back in np.arange(math.ceil(length_m / self.step_m), -1, -1) * self.step_m:
            self.points.append((pose.x - back * c, pose.y - back * s))

    def behind(self, leader: Pose, walk_m: float) -> list[tuple[float, float]]:
        """The trail from the leader backwards (newest first), ``walk_m`` of it where it exists."""
        out = [(leader.x, leader.y)]
        walked = 0.0
        for p in reversed(self.points):
            walked += math.dist(out[-1], p)
            out.append(p)
            if walked >= walk_m:
                break
        return out

    def _polyline(self, leader: Pose) -> tuple[np.ndarray, np.ndarray]:
        """Points from the leader backwards and their arc length from it; straight behind the
        leader when there is no trail yet."""
        # Points closer than half a step to the leader would give the first segment a direction
        # from the estimate's noise.
        here = (leader.x, leader.y)
        newest_first = list(reversed(self.points))
        while newest_first and math.dist(newest_first[0], here) <= self.step_m / 2:
            newest_first.pop(0)
        pts = [here] + newest_first
        if len(pts) < 2:
            pts.append(leader.compose(-1.0, 0.0))
        arr = np.asarray(pts, float)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(arr, axis=0).T))])
        return arr, s

    @staticmethod
    def _at(arr: np.ndarray, s: np.ndarray, back_m: np.ndarray) -> np.ndarray:
        """The points ``back_m`` (array, m) from the leader along the polyline (k x 2), extended
        straight past its end."""
        out = np.stack([np.interp(back_m, s, arr[:, 0]), np.interp(back_m, s, arr[:, 1])], axis=1)
        past = back_m > s[-1]
        if past.any():
            d = arr[-1] - arr[-2]
            d = d / max(float(np.hypot(*d)), 1e-9)
            out[past] = arr[-1] + (back_m[past] - s[-1])[:, None] * d
        return out

    def place(self, leader: Pose, offsets: dict[str, tuple[float, float]]) -> dict[str, TrailSlot]:
        """Each offset (leader frame, m) as a slot in the trail frame."""
        keys = list(offsets)
        if not keys:
            return {}
        off = np.array([offsets[k] for k in keys], float).reshape(-1, 2)
        dx, dy = off[:, 0], off[:, 1]
        arr, s = self._polyline(leader)
        back, w = np.maximum(-dx, 0.0), self.tangent_m
        ahead_pt, centre, behind_pt = (self._at(arr, s, np.maximum(0.0, back - w)), self._at(arr, s, back),
                                       self._at(arr, s, back + w))
        t = ahead_pt - behind_pt
        yaw = np.where(np.hypot(t[:, 0], t[:, 1]) > 1e-9, np.arctan2(t[:, 1], t[:, 0]), leader.yaw)
        x, y = centre[:, 0] - dy * np.sin(yaw), centre[:, 1] + dy * np.cos(yaw)
        kappa = _curvature(ahead_pt, centre, behind_pt)
        # Offset this far from a bend this sharp, a slot would fold onto its neighbours (the offset
        # curve's cusp): blend to the rigid slot as |kappa * dy| goes from FOLD_FROM to FOLD_TO.
        # Slots level with or ahead of the leader are rigid.
        rigid = np.clip((np.abs(kappa * dy) - FOLD_FROM) / (FOLD_TO - FOLD_FROM), 0.0, 1.0)
        rigid[dx >= 0] = 1.0
        c, sn = math.cos(leader.yaw), math.sin(leader.yaw)
        rx, ry = leader.x + c * dx - sn * dy, leader.y + sn * dx + c * dy
        x, y = x + rigid * (rx - x), y + rigid * (ry - y)
        yaw = yaw + rigid * np.remainder(leader.yaw - yaw + math.pi, math.tau) - rigid * math.pi
        kappa = kappa * (1.0 - rigid)
        return {k: TrailSlot(float(x[i]), float(y[i]), float(yaw[i]), float(kappa[i])) for i, k in enumerate(keys)}


def _curvature(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Heading change per metre over the chords a <- b <- c (a nearest the leader), per row."""
    h1 = np.arctan2(a[:, 1] - b[:, 1], a[:, 0] - b[:, 0])
    h2 = np.arctan2(b[:, 1] - c[:, 1], b[:, 0] - c[:, 0])
    span = (np.hypot(*(a - b).T) + np.hypot(*(b - c).T)) / 2
    turn = np.remainder(h1 - h2 + math.pi, math.tau) - math.pi
    return np.where(span > 1e-9, turn / np.maximum(span, 1e-9), 0.0)
