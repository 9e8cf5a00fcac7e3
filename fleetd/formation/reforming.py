"""Re-forming without collisions (S12): robots move from their current positions to their new
slots along straight lines, in one of two modes.

``yield`` is the thesis's rule: every robot drives straight at its slot at the constant
speed ``speed_mps``; a robot within ``goal_tol_m`` (d*) of its slot has arrived; when two
robots come within the safety distance ``safety_m`` (d), the one nearer its own slot stops
and lets the other pass (step ⑤: if d_ig > d_jg, R_j waits, else R_i).  "Lets pass" is
kept until the two are more than d apart again: re-deciding at every instant makes the two
take turns, each step bringing the mover nearer its slot than the one waiting, and walks
both into the crossing point.  A robot whose next step brings it nearer a static obstacle
within d waits the same way (an obstacle never gives way; `obstacle_waits`).  Nothing in the rule keeps a moving
robot off one that has already arrived (it is nearest its slot, so it is the one that
"waits"), and robots can hold each other up in a cycle: `simulate_yield` counts both
(collisions, deadlocks) rather than hide them.

``capt`` has a guarantee (Turpin, Michael & Kumar, "CAPT", IJRR 2014): with the assignment
that minimises the sum of squared distances (`fleetd.formation.auction`) and all robots on
straight lines that start and end together (x_i(t) = s_i + (g_i - s_i) t/T), no two robots
of radius R come closer than 2R if every two starts and every two goals are more than
2√2·R apart.  `capt_condition` checks that; `plan_reform` uses CAPT where it holds and the
yield rule where it does not.  `capt_min_separation` is the exact closest approach of the
synchronised lines (a quadratic per pair), not a sampled one.

``guarded`` never lets two robots come closer than the safety distance d (nor closer than
they are, when they start closer): every step, robots in turn (the one farthest from its slot
first) take the step toward their slot, or the first of a fan of headings turned from it up to
90 degrees, whose straight move keeps d from every other robot's move of the same step (the
exact closest approach of the two synchronised segments, `guarded_steps`); a robot none of
whose headings is clear holds.  Robots marked fixed (the leader holding the anchor, robots
that arrived) never move and are kept clear of like the others.  Deadlocks are possible and
counted; collisions are not, by construction, as long as d >= 2R.

Positions are world metres (n x 2); times seconds.  Pure: no clock, no I/O.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fleetd.formation.auction import assign_slots


@dataclass(frozen=True)
class ReformParams:
    speed_mps: float = 0.5          # v: constant speed along the straight line
    safety_m: float = 1.0           # d: two robots this close make one wait
    goal_tol_m: float = 0.05        # d*: arrived
    radius_m: float = 0.3           # R: a collision is two centres closer than 2R
    dt_s: float = 0.02
    max_time_s: float = 120.0
    deadlock_s: float = 5.0         # nobody moving this long while someone has not arrived
    standing_m: float = 0.8         # guarded: kept from robots that stand (between 2R and d)


@dataclass
class ReformResult:
    mode: str                       # "yield" or "capt"
    time_s: float                   # until every robot arrived (max_time_s if not)
    arrived: bool
    collisions: int                 # pairs that came closer than 2R (each pair counted once)
    deadlock: bool
    min_separation_m: float
    assignment: np.ndarray = field(repr=False)   # slot of each robot


def capt_condition(starts, goals, radius_m: float) -> bool:
    """Every two starts and every two goals more than 2√2·R apart."""
    return _min_pairwise(starts) > 2 * math.sqrt(2) * radius_m and _min_pairwise(goals) > 2 * math.sqrt(2) * radius_m


def _min_pairwise(p) -> float:
    p = np.asarray(p, float)
    if len(p) < 2:
        return math.inf
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    return float(d[np.triu_indices(len(p), 1)].min())


def _closest_approach(s: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Per pair (i < j), the closest two robots come on synchronised straight lines s -> g."""
    i, j = np.triu_indices(len(s), 1)
    r0 = s[i] - s[j]                              # relative position at tau = 0
    dv = (g[i] - s[i]) - (g[j] - s[j])            # its change over the whole move (tau in [0, 1])
    a = (dv * dv).sum(axis=1)
    b = (r0 * dv).sum(axis=1)
    tau = np.where(a > 1e-15, np.clip(-b / np.maximum(a, 1e-15), 0.0, 1.0), 0.0)
    return np.linalg.norm(r0 + tau[:, None] * dv, axis=1)


def capt_min_separation(starts, goals) -> float:
    """The closest two robots come on synchronised straight lines from ``starts`` to ``goals``."""
    s, g = np.asarray(starts, float), np.asarray(goals, float)
    return float(_closest_approach(s, g).min()) if len(s) > 1 else math.inf


def simulate_capt(starts, goals_assigned, params: ReformParams) -> ReformResult:
    """Synchronised straight lines: the farthest robot at ``speed_mps``, the others slower."""
    s, g = np.asarray(starts, float), np.asarray(goals_assigned, float)
    t = float(np.linalg.norm(g - s, axis=1).max() / params.speed_mps) if len(s) else 0.0
    closest = _closest_approach(s, g) if len(s) > 1 else np.zeros(0)
    sep = float(closest.min()) if len(closest) else math.inf
    collisions = int((closest < 2 * params.radius_m).sum())
    return ReformResult("capt", t, True, collisions, False, sep, np.arange(len(s)))


def _obstacle_clearance(points: np.ndarray, obstacles: list[np.ndarray]) -> np.ndarray:
    """Distance from each point to the nearest obstacle polygon's boundary (inf without obstacles);
    a point inside a polygon gets 0."""
    out = np.full(len(points), np.inf)
    for poly in obstacles:
        p = np.asarray(poly, float)
        a, b = p, np.roll(p, -1, axis=0)
        ab = b - a
        t = np.clip(((points[:, None] - a[None]) * ab[None]).sum(axis=2) / np.maximum((ab * ab).sum(axis=1), 1e-12),
                    0.0, 1.0)
        closest = a[None] + t[..., None] * ab[None]
        d = np.linalg.norm(points[:, None] - closest, axis=2).min(axis=1)
        x, y = points[:, 0:1], points[:, 1:2]
        crosses = ((a[:, 1] > y) != (b[:, 1] > y)) & \
            (x < a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / np.where(b[:, 1] != a[:, 1], b[:, 1] - a[:, 1], 1e-12))
        inside = crosses.sum(axis=1) % 2 == 1
        out = np.minimum(out, np.where(inside, 0.0, d))
    return out


class _Contacts:
    """Collisions (pairs whose centres came closer than 2R, each pair once per contact) and the
    least separation, over the positions of a simulated re-form."""

    def __init__(self, pos: np.ndarray, radius_m: float):
        n = len(pos)
        self.radius_m = radius_m
        self._touching = np.zeros((n, n), bool)
        self._pairs: set[tuple[int, int]] = set()
        self._iu = np.triu_indices(n, 1)
        self.min_separation_m = _min_pairwise(pos)

    def see(self, pos: np.ndarray) -> None:
        if len(pos) < 2:
            return
        sep = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        self.min_separation_m = min(self.min_separation_m, float(sep[self._iu].min()))
        now = sep < 2 * self.radius_m
        for a, b in zip(*np.nonzero(np.triu(now & ~self._touching, 1))):
            self._pairs.add((int(a), int(b)))
        self._touching = now

    @property
    def collisions(self) -> int:
        return len(self._pairs)


def yield_waits(positions, goals, safety_m: float, yielder: dict[tuple[int, int], int]) -> np.ndarray:
    """The thesis's step ⑤ for one instant: which robots wait.  For each pair within ``safety_m``
    the one nearer its own goal waits until the two are farther apart again; ``yielder`` holds
    those decisions between calls (pair -> the robot that gives way) and is updated in place."""
    pos, goal = np.asarray(positions, float), np.asarray(goals, float)
    to_goal = np.linalg.norm(goal - pos, axis=1)
    dij = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    close = {(int(a), int(b)) for a, b in zip(*np.nonzero(np.triu(dij <= safety_m, 1)))}
    for pair in list(yielder):
        if pair not in close:
            del yielder[pair]          # the other has passed: free to go
    waits = np.zeros(len(pos), bool)
    for a, b in close:
        if (a, b) not in yielder:
            yielder[(a, b)] = b if to_goal[a] > to_goal[b] else a
        waits[yielder[(a, b)]] = True
    return waits


def obstacle_waits(positions, goals, clearance, safety_m: float, step_m: float = 0.1) -> np.ndarray:
    """The thesis's rule for static obstacles: a robot whose next ``step_m`` toward its goal brings
    it nearer an obstacle that is within ``safety_m`` waits (an obstacle never gives way).  Moving
    away from or along an obstacle is allowed, so a robot that starts near a wall is not stuck.
    ``clearance``: world points (n x 2) -> distance (m) to the nearest obstacle."""
    pos, goal = np.asarray(positions, float).reshape(-1, 2), np.asarray(goals, float).reshape(-1, 2)
    to_goal = np.linalg.norm(goal - pos, axis=1)
    step = np.minimum(step_m, to_goal)[:, None] * (goal - pos) / np.maximum(to_goal, 1e-12)[:, None]
    here, ahead = clearance(pos), clearance(pos + step)
    return (to_goal > 1e-9) & (ahead < safety_m) & (ahead < here - 1e-9)


def simulate_yield(starts, goals_assigned, params: ReformParams, obstacles: list | None = None) -> ReformResult:
    """The thesis's rule, stepped every ``dt_s`` (robot i drives at goal i)."""
    pos = np.array(starts, float)
    goal = np.asarray(goals_assigned, float)
    obs = [np.asarray(o, float) for o in (obstacles or [])]
    n = len(pos)
    v, d, dstar = params.speed_mps, params.safety_m, params.goal_tol_m
    yielder: dict[tuple[int, int], int] = {}   # pair within d -> the robot that gives way
    contacts = _Contacts(pos, params.radius_m)
    t, still_for = 0.0, 0.0
    while t < params.max_time_s:
        to_goal = np.linalg.norm(goal - pos, axis=1)
        active = to_goal > dstar
        if not active.any():
            return ReformResult("yield", t, True, contacts.collisions, False, contacts.min_separation_m, np.arange(n))
        waits = yield_waits(pos, goal, d, yielder)
        step = np.minimum(v * params.dt_s, to_goal)
        direction = (goal - pos) / np.maximum(to_goal, 1e-12)[:, None]
        nxt = pos + direction * step[:, None]
        if obs:
            waits |= obstacle_waits(pos, goal, lambda p: _obstacle_clearance(p, obs), d, max(float(step.max()), 1e-6))
        moving = active & ~waits
        pos = np.where(moving[:, None], nxt, pos)
        t += params.dt_s
        still_for = 0.0 if moving.any() else still_for + params.dt_s
        contacts.see(pos)
        if still_for >= params.deadlock_s:
            return ReformResult("yield", t, False, contacts.collisions, True, contacts.min_separation_m, np.arange(n))
    return ReformResult("yield", params.max_time_s, False, contacts.collisions, False, contacts.min_separation_m, np.arange(n))


# Headings tried after the direct one, radians off the line to the slot (the fan of `guarded_steps`).
FAN_RAD = tuple(math.radians(a) for a in (30, -30, 60, -60, 90, -90))


def guarded_steps(positions, goals, step_m: float, safety_m: float, fixed=None, clearance=None,
                  obstacle_m: float = 0.0, standing_m=None) -> np.ndarray:
    """Where each robot is after one guarded step (see the module's ``guarded``): the step of
    length min(``step_m``, distance left) toward its goal, or along the first clear heading of
    `FAN_RAD`, taken only if its closest approach to every other robot's step (already chosen,
    or standing) is at least min(``safety_m``, their distance now), and, with ``clearance``
    (points -> distance to obstacles), if it does not bring the robot nearer an obstacle within
    ``obstacle_m``.  ``fixed`` (bool per robot) never move, and are kept ``standing_m`` from
    (default ``safety_m``; a number, or one per robot): a standing robot cannot step into
    another's way, so it needs less room, and two robots at their slots one spacing apart leave
    room to pass between them."""
    pos = np.asarray(positions, float).reshape(-1, 2)
    goal = np.asarray(goals, float).reshape(-1, 2)
    n = len(pos)
    nxt = pos.copy()
    fixed = np.zeros(n, bool) if fixed is None else np.asarray(fixed, bool)
    to_goal = np.linalg.norm(goal - pos, axis=1)
    here_clear = clearance(pos) if clearance is not None else None
    turns = np.array((0.0, *FAN_RAD))
    for i in sorted(range(n), key=lambda k: (-to_goal[k], k)):
        if fixed[i] or to_goal[i] <= 1e-9:
            continue
        # only robots that one step of each could bring within safety_m matter
        others = (np.arange(n) != i) & (np.linalg.norm(pos - pos[i], axis=1) < safety_m + 2 * step_m + 1e-6)
        base = math.atan2(goal[i, 1] - pos[i, 1], goal[i, 0] - pos[i, 0])
        length = min(step_m, float(to_goal[i]))
        fan = turns if length >= step_m else turns[:1]     # the last bit to the slot is straight or not at all
        cands = pos[i] + length * np.stack([np.cos(base + fan), np.sin(base + fan)], axis=1)
        ok = np.ones(len(fan), bool)
        if others.any():
            q0, q1 = pos[others], nxt[others]
            standing = np.broadcast_to(safety_m if standing_m is None else standing_m, (n,))[others]
            keep = np.where(fixed[others], standing, safety_m)
            need = np.minimum(keep, np.linalg.norm(q0 - pos[i], axis=1) - 1e-9)
            r0 = pos[i] - q0                                            # (m, 2)
            dv = (cands - pos[i])[:, None, :] - (q1 - q0)[None]         # (c, m, 2)
            a = (dv * dv).sum(axis=2)
            b = (r0[None] * dv).sum(axis=2)
            tau = np.where(a > 1e-15, np.clip(-b / np.maximum(a, 1e-15), 0.0, 1.0), 0.0)
            closest = np.linalg.norm(r0[None] + tau[..., None] * dv, axis=2)
            ok &= (closest >= need[None]).all(axis=1)
        if clearance is not None and ok.any():
            ahead = clearance(cands)
            ok &= ~((ahead < obstacle_m) & (ahead < here_clear[i] - 1e-9))
        if ok.any():
            nxt[i] = cands[int(np.argmax(ok))]
    return nxt


def simulate_guarded(starts, goals_assigned, params: ReformParams, fixed=None, obstacles: list | None = None) -> ReformResult:
    """``guarded`` stepped every ``dt_s`` (robot i drives at goal i; ``fixed`` robots stand)."""
    pos = np.array(starts, float)
    goal = np.asarray(goals_assigned, float)
    n = len(pos)
    fixed = np.zeros(n, bool) if fixed is None else np.asarray(fixed, bool)
    obs = [np.asarray(o, float) for o in (obstacles or [])]
    clearance = (lambda p: _obstacle_clearance(p, obs)) if obs else None
    contacts = _Contacts(pos, params.radius_m)
    t, still_for = 0.0, 0.0
    while t < params.max_time_s:
        arrived = np.linalg.norm(goal - pos, axis=1) <= params.goal_tol_m
        if (arrived | fixed).all():
            return ReformResult("guarded", t, True, contacts.collisions, False, contacts.min_separation_m, np.arange(n))
        nxt = guarded_steps(pos, goal, params.speed_mps * params.dt_s, params.safety_m, fixed | arrived, clearance,
                            params.safety_m, params.standing_m)
        moved = bool((np.abs(nxt - pos) > 1e-12).any())
        pos = nxt
        t += params.dt_s
        still_for = 0.0 if moved else still_for + params.dt_s
        contacts.see(pos)
        if still_for >= params.deadlock_s:
            return ReformResult("guarded", t, False, contacts.collisions, True, contacts.min_separation_m, np.arange(n))
    return ReformResult("guarded", params.max_time_s, False, contacts.collisions, False, contacts.min_separation_m, np.arange(n))


def plan_reform(positions, slots, params: ReformParams, mode: str = "capt",
                obstacles: list | None = None, fixed: int = 0) -> ReformResult:
    """Assign robots to ``slots`` (auction, least Σ squared distance) and re-form in ``mode``:
    ``capt`` (falls back to ``yield`` where its condition does not hold, or with obstacles,
    which CAPT does not know), ``yield`` or ``guarded``.  The first ``fixed`` robots stand where
    they are (the leader holding the anchor): in ``guarded`` they are kept clear of, in the
    others they are only counted.  The result's ``assignment`` gives each robot's slot (a fixed
    robot's: -1)."""
    if mode not in ("capt", "yield", "guarded"):
        raise ValueError(f"unknown re-forming mode {mode!r}; known: capt, yield, guarded")
    p, s = np.asarray(positions, float), np.asarray(slots, float)
    holds, _ = assign_slots(p[fixed:], s)
    goals = np.vstack([p[:fixed], s[holds]])
    still = np.arange(len(p)) < fixed
    if mode == "guarded":
        result = simulate_guarded(p, goals, params, still, obstacles)
    elif mode == "capt" and not obstacles and capt_condition(p, goals, params.radius_m):
        result = simulate_capt(p, goals, params)
    else:
        result = simulate_yield(p, goals, params, obstacles)
    result.assignment = np.concatenate([np.full(fixed, -1), holds])
    return result
