"""How the followers move to their new slots while the group re-forms (S12), as the station
commands it.

- ``direct``: each follower is sent its final slot and gets there with its own slot law.
- ``yield``: the same, with the thesis's rule applied by the station each tick: of two
  followers within ``safety_m``, the one nearer its slot is told to hold where it is until
  the other has passed (`fleetd.formation.reforming.yield_waits`).
- ``guarded`` (the default): each tick every follower is sent a point ``GUARD_HORIZON_S`` of
  travel ahead along the first heading toward its slot whose move keeps ``safety_m`` from every
  other robot's move, the leader holding the anchor included, and from obstacles
  (`fleetd.formation.reforming.guarded_steps`); with none clear it holds.  The only mode that
  keeps the followers off the leader: turned around, the others drove through it.
- ``capt``: synchronised straight lines (CAPT): each follower is sent a slot moving from
  where it was when the re-form began to its new slot, all arriving together after
  T = (longest distance) / ``speed_mps``.  With the auction's assignment no two come closer
  than 2R if starts and goals are 2√2·R apart (`capt_condition`); where they are not, or a
  line passes within ``obstacle_m`` of an obstacle (CAPT knows none), the re-form runs as ``yield``.

With ``clearance`` (world points -> distance to the nearest obstacle, m), ``yield`` also holds
a follower whose next step would bring it nearer an obstacle within ``obstacle_m`` (the thesis's
rule for static obstacles, `fleetd.formation.reforming.obstacle_waits`).  The station passes a
robot's radius plus ``mission.formation_margin_m``: the room the shape choice keeps for each
robot, so that slots the choice found room for can be reached.

Pure: times and positions come in (world frame, m, s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from fleetd.formation.reforming import capt_condition, guarded_steps, obstacle_waits, yield_waits

Point = tuple[float, float]
LEADER = "__leader__"      # guarded: the key of the leader's position in `ReformMotion.targets`
PARKED = "__parked__"      # guarded: the prefix of robots standing outside the group (a fault, lost)
PROGRESS_M = 0.05          # nearer its slot by this much is progress (`ReformMotion.stalled`)
GUARD_HORIZON_S = 0.5      # guarded: how far ahead (in travel time) each follower's next point is
STANDING_SHARE = 0.5       # guarded: a standing robot is kept 2R + this share of (safety_m - 2R) from


@dataclass(frozen=True)
class Target:
    x: float
    y: float
    yaw: float | None      # None: the slot's own heading
    v_ref: float           # how fast the target itself moves (m/s)
    hold: bool             # told to wait where it is


class ReformMotion:
    def __init__(self, mode: str, starts: dict[str, Point], goals: dict[str, Point], t0_s: float, speed_mps: float,
                 safety_m: float, radius_m: float, clearance: Callable[[np.ndarray], np.ndarray] | None = None,
                 obstacle_m: float = 0.0, anchor: Point | None = None, arrived_m: float = 0.25):
        """``anchor``: where the leader stands (kept clear of in ``guarded``); ``arrived_m``: a
        follower this near its slot stands (``guarded``)."""
        self.ids = sorted(goals)
        self.speed_mps, self.radius_m, self.anchor, self.arrived_m = speed_mps, radius_m, anchor, arrived_m
        self.s = np.array([starts[i] for i in self.ids], float).reshape(-1, 2)
        self.g = np.array([goals[i] for i in self.ids], float).reshape(-1, 2)
        self.t0, self.safety_m, self.clearance, self.obstacle_m = t0_s, safety_m, clearance, obstacle_m
        if mode == "capt" and not (capt_condition(self.s, self.g, radius_m) and self._lines_clear()):
            mode = "yield"
        self.mode = mode
        longest = float(np.linalg.norm(self.g - self.s, axis=1).max()) if self.ids else 0.0
        self.duration_s = longest / speed_mps if mode == "capt" else 0.0
        self._yielder: dict[tuple[int, int], int] = {}
        self._least: np.ndarray | None = None     # each follower's least distance to its slot so far
        self._progress_at = t0_s

    def _lines_clear(self) -> bool:
        """Every straight line from start to slot keeps ``obstacle_m`` from the obstacles (sampled every 0.1 m)."""
        if self.clearance is None or not self.ids:
            return True
        longest = float(np.linalg.norm(self.g - self.s, axis=1).max())
        tau = np.linspace(0.0, 1.0, max(2, int(longest / 0.1) + 1))[:, None, None]
        points = (self.s[None] + tau * (self.g - self.s)[None]).reshape(-1, 2)
        return bool((self.clearance(points) >= self.obstacle_m).all())

    def progress(self, now_s: float) -> float:
        """How far along the synchronised lines (1 when not ``capt``)."""
        if self.duration_s <= 0:
            return 1.0
        return min(1.0, max(0.0, (now_s - self.t0) / self.duration_s))

    def finished(self, now_s: float) -> bool:
        """CAPT's synchronised lines (if any) have arrived."""
        return self.progress(now_s) >= 1.0

    def arrived(self, positions: dict[str, Point]) -> bool:
        """Every follower is within ``arrived_m`` of its final slot, where it reports itself.  (The
        agents' ``at_slot`` is about the point they are sent: a follower told to hold, or sent the
        next point of a guarded step, is at it long before it is at its slot.)"""
        return not self.short_of_slot(positions)

    def short_of_slot(self, positions: dict[str, Point]) -> tuple[str, ...]:
        """The followers farther than ``arrived_m`` from their final slots."""
        far = np.linalg.norm(self.g - self._here(positions), axis=1) > self.arrived_m
        return tuple(rid for rid, f in zip(self.ids, far) if f)

    def stalled(self, now_s: float, positions: dict[str, Point], stall_s: float) -> bool:
        """No follower has come ``PROGRESS_M`` nearer its slot than it had been for ``stall_s``: the
        rest of the way is left to keeping formation (a slot nobody can reach must not hold the group
        for good).  Called each tick; it keeps each follower's least distance so far."""
        d = np.linalg.norm(self.g - self._here(positions), axis=1)
        if self._least is None or len(self._least) != len(d):
            self._least, self._progress_at = d, now_s
        elif (d < self._least - PROGRESS_M).any():
            self._least, self._progress_at = np.minimum(self._least, d), now_s
        return now_s - self._progress_at >= stall_s

    def _here(self, positions: dict[str, Point]) -> np.ndarray:
        return np.array([positions.get(rid, tuple(self.s[k])) for k, rid in enumerate(self.ids)], float).reshape(-1, 2)

    def targets(self, now_s: float, positions: dict[str, Point]) -> dict[str, Target]:
        out: dict[str, Target] = {}
        if self.mode == "guarded":
            return self._guarded(positions)
        if self.mode == "capt":
            tau = self.progress(now_s)
            for k, rid in enumerate(self.ids):
                d = self.g[k] - self.s[k]
                length = float(np.hypot(*d))
                p = self.s[k] + tau * d
                moving = tau < 1.0 and length > 1e-6
                out[rid] = Target(float(p[0]), float(p[1]), math.atan2(d[1], d[0]) if moving else None,
                                  length / self.duration_s if moving else 0.0, False)
            return out
        waits = np.zeros(len(self.ids), bool)
        if self.mode == "yield" and self.ids:
            here = self._here(positions)
            waits = yield_waits(here, self.g, self.safety_m, self._yielder)
            if self.clearance is not None:
                waits |= obstacle_waits(here, self.g, self.clearance, self.obstacle_m)
        for k, rid in enumerate(self.ids):
            if waits[k]:
                x, y = positions[rid]
                out[rid] = Target(x, y, None, 0.0, True)
            else:
                out[rid] = Target(float(self.g[k, 0]), float(self.g[k, 1]), None, 0.0, False)
        return out

    def _guarded(self, positions: dict[str, Point]) -> dict[str, Target]:
        here = self._here(positions)
        goals = self.g
        standing = np.linalg.norm(goals - here, axis=1) <= self.arrived_m
        keep = np.full(len(self.ids), 2 * self.radius_m + STANDING_SHARE * max(0.0, self.safety_m - 2 * self.radius_m))
        if self.anchor is not None:
            # the leader, last: it does not translate, but turns on the spot and creeps, so it is
            # kept the full safety distance from, where it reports itself (the anchor if unknown)
            leader = positions.get(LEADER, self.anchor)
            here, goals = np.vstack([here, leader]), np.vstack([goals, leader])
            standing, keep = np.append(standing, True), np.append(keep, self.safety_m)
        parked = [xy for key, xy in positions.items() if key.startswith(PARKED)]
        if parked:         # robots out of the group stand where they stopped: kept the full safety distance from
            p = np.asarray(parked, float).reshape(-1, 2)
            here, goals = np.vstack([here, p]), np.vstack([goals, p])
            standing = np.append(standing, np.ones(len(p), bool))
            keep = np.append(keep, np.full(len(p), self.safety_m))
        step = self.speed_mps * GUARD_HORIZON_S
        nxt = guarded_steps(here, goals, step, self.safety_m, standing, self.clearance, self.obstacle_m, keep)
        out: dict[str, Target] = {}
        for k, rid in enumerate(self.ids):
            if standing[k]:
                out[rid] = Target(float(self.g[k, 0]), float(self.g[k, 1]), None, 0.0, False)
                continue
            d = nxt[k] - here[k]
            moved = float(np.hypot(*d))
            if moved < 1e-9:
                out[rid] = Target(float(here[k, 0]), float(here[k, 1]), None, 0.0, True)
                continue
            # the point ahead, moving at the re-form's speed along the clear heading
            out[rid] = Target(float(nxt[k, 0]), float(nxt[k, 1]), math.atan2(d[1], d[0]), self.speed_mps, False)
        return out
