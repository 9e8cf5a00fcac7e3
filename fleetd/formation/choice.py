"""Choosing a formation from the room ahead (S9): the widest preferred shape the group can pass in.

`free_sides_along` measures, every ``step_m`` along the next ``ahead_m`` of the route, how
far the free space reaches on the left and on the right of it (perpendicular rays on an
occupancy mask, up to ``max_m`` each side), and returns the least reach on each side: the
room the group has next.  The two sides are kept apart because obstacles are not symmetric
about the route: a wall 1.5 m to the left with open ground to the right is 16 m of free width
but no room for a wedge's left arm.  `free_width_along` is the narrowest left + right.

`FormationChooser` holds the current shape.  A shape *fits* when, on each side, its slots'
reach from the leader's line (`Shape.extent_m`) plus a robot's radius plus ``margin_m`` is at
most the room on that side.  Each call it:
- keeps the current shape while it fits and no shape earlier in ``preference`` fits with
  ``hysteresis_m`` to spare (half on each side);
- otherwise takes the first shape in ``preference`` that fits (narrowing at once when the
  current one no longer fits, widening only with the spare room, so that a width hovering at
  a threshold does not make the group flap between two shapes);
- when nothing fits, takes the narrowest shape (a column is as narrow as one robot).

Pure: metres, world frame; the mask is the occupancy grid's (row 0 south).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fleetd.formation.shapes import shape


def _reach_along(blocked: np.ndarray, res_m: float, x0_m: float, y0_m: float, route: list[tuple[float, float]],
                 ahead_m: float, step_m: float, max_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Per sample along the route, the free reach (m) to its left and to its right."""
    pts = np.asarray(route, float)
    open_ground = (np.array([max_m]), np.array([max_m]))
    if len(pts) < 2:
        return open_ground
    samples, normals = [], []
    walked = 0.0
    for a, b in zip(pts[:-1], pts[1:]):
        seg = b - a
        length = float(np.hypot(*seg))
        if length < 1e-9:
            continue
        t = np.arange(0.0, length, step_m)
        t = t[walked + t <= ahead_m]
        d = seg / length
        samples.append(a + t[:, None] * d)
        normals.append(np.tile([-d[1], d[0]], (len(t), 1)))
        walked += length
        if walked >= ahead_m:
            break
    if not samples:
        return open_ground
    p, nrm = np.concatenate(samples), np.concatenate(normals)
    reach = np.arange(res_m / 2, max_m, res_m / 2)

    def side(sign: float) -> np.ndarray:
        q = p[:, None, :] + sign * reach[None, :, None] * nrm[:, None, :]
        rows = np.floor((q[..., 1] - y0_m) / res_m).astype(int)
        cols = np.floor((q[..., 0] - x0_m) / res_m).astype(int)
        h, w = blocked.shape
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        hit = np.zeros(rows.shape, bool)
        hit[inside] = blocked[rows[inside], cols[inside]] > 0
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), len(reach))
        return np.where(first < len(reach), reach[np.minimum(first, len(reach) - 1)], max_m)

    return side(1.0), side(-1.0)


def free_sides_along(blocked: np.ndarray, res_m: float, x0_m: float, y0_m: float, route: list[tuple[float, float]],
                     ahead_m: float = 10.0, step_m: float = 0.5, max_m: float = 15.0) -> tuple[float, float]:
    """The least free reach (m) to the left and to the right of the first ``ahead_m`` of ``route``
    (``max_m`` each in the open)."""
    left, right = _reach_along(blocked, res_m, x0_m, y0_m, route, ahead_m, step_m, max_m)
    return float(left.min()), float(right.min())


def free_width_along(blocked: np.ndarray, res_m: float, x0_m: float, y0_m: float, route: list[tuple[float, float]],
                     ahead_m: float = 10.0, step_m: float = 0.5, max_m: float = 15.0) -> float:
    """The narrowest free width (m) across the first ``ahead_m`` of ``route``; ``2 * max_m`` in the open."""
    left, right = _reach_along(blocked, res_m, x0_m, y0_m, route, ahead_m, step_m, max_m)
    return float((left + right).min())


@dataclass
class FormationChooser:
    """``preference``: shape names, most wanted first (the last should be the narrowest)."""

    preference: tuple[str, ...] = ("wedge", "column")
    robot_radius_m: float = 0.3
    margin_m: float = 0.3
    hysteresis_m: float = 1.0
    current: str = field(default="")

    def __post_init__(self) -> None:
        for name in self.preference:
            shape(name)   # unknown names fail here, naming the known ones
        if not self.current:
            self.current = self.preference[0]

    def needed_m(self, name: str, n: int, spacing_m: float) -> tuple[float, float]:
        """The room (m) shape ``name`` needs for ``n`` robots on the left and on the right of the leader's line."""
        left, right = shape(name).extent_m(n, spacing_m)
        pad = self.robot_radius_m + self.margin_m
        return left + pad, right + pad

    def choose(self, left_m: float, right_m: float, n: int, spacing_m: float) -> str:
        """The shape for ``left_m`` / ``right_m`` of room either side of the route."""
        def fits(name: str, spare_m: float = 0.0) -> bool:
            need_l, need_r = self.needed_m(name, n, spacing_m)
            return need_l + spare_m <= left_m and need_r + spare_m <= right_m

        rank = {name: k for k, name in enumerate(self.preference)}
        cur = self.current if self.current in rank else self.preference[0]
        wider = self.preference[:rank[cur]]
        half = self.hysteresis_m / 2
        if fits(cur) and not any(fits(name, half) for name in wider):
            return cur
        if not fits(cur):
            pick = next((name for name in self.preference if fits(name)), None)
        else:
            pick = next((name for name in wider if fits(name, half)), cur)
        if pick is None:
            pick = min(self.preference, key=lambda name: (sum(self.needed_m(name, n, spacing_m)), rank[name]))
        self.current = pick
        return pick
