"""Choosing a formation from the room ahead (S9): the widest preferred shape the group can pass in.

`free_width_along` measures, every ``step_m`` along the next ``ahead_m`` of the route, how
far the free space reaches on either side of it (perpendicular rays on an occupancy mask,
up to ``max_m`` each side), and returns the narrowest of those widths: the gap the group
must pass next.

`FormationChooser` holds the current shape.  A shape *fits* when its width across the
direction of travel plus the robots' diameter plus ``margin_m`` on each side is at most the
free width.  Each call it:
- keeps the current shape while it fits and no shape earlier in ``preference`` fits with
  ``hysteresis_m`` to spare;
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


def free_width_along(blocked: np.ndarray, res_m: float, x0_m: float, y0_m: float, route: list[tuple[float, float]],
                     ahead_m: float = 10.0, step_m: float = 0.5, max_m: float = 15.0) -> float:
    """The narrowest free width (m) across the first ``ahead_m`` of ``route``; ``2 * max_m`` in the open."""
    pts = np.asarray(route, float)
    if len(pts) < 2:
        return 2 * max_m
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
        return 2 * max_m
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

    return float((side(1.0) + side(-1.0)).min())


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

    def needed_m(self, name: str, n: int, spacing_m: float) -> float:
        """The free width shape ``name`` needs for ``n`` robots."""
        return shape(name).width_m(n, spacing_m) + 2 * self.robot_radius_m + 2 * self.margin_m

    def choose(self, free_width_m: float, n: int, spacing_m: float) -> str:
        fits = {name: self.needed_m(name, n, spacing_m) <= free_width_m for name in self.preference}
        roomy = {name: self.needed_m(name, n, spacing_m) + self.hysteresis_m <= free_width_m for name in self.preference}
        rank = {name: k for k, name in enumerate(self.preference)}
        cur = self.current if self.current in rank else self.preference[0]
        if fits.get(cur, False) and not any(roomy[name] for name in self.preference[:rank[cur]]):
            return cur
        if not fits.get(cur, False):
            pick = next((name for name in self.preference if fits[name]), None)
        else:
            pick = next((name for name in self.preference[:rank[cur]] if roomy[name]), cur)
        if pick is None:
            pick = min(self.preference, key=lambda name: (self.needed_m(name, n, spacing_m), rank[name]))
        self.current = pick
        return pick

