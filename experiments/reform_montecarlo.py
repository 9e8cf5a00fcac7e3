"""Monte-Carlo check of re-forming (S12): ``python experiments/reform_montecarlo.py [--trials 1000] [--seed 12]``.

Two kinds of trial, ``--trials`` of each, 4-12 robots, every one re-formed in the three modes
of `fleetd.formation.reforming` on the auction's assignment: ``yield`` (the thesis's rule),
``capt`` (falls back to ``yield`` where its condition does not hold) and ``guarded``.

* ``reshape``: from one formation to another: a random shape of `fleetd.formation.shapes`
  (2 m spacing) at a random heading, each robot up to 0.3 m off its slot, to another random
  shape turned up to 90 degrees and moved up to 4 m; one trial in five starts instead from
  positions scattered over a square (none closer than 2R, some closer than CAPT's 2√2·R).
  All robots move.
* ``turns``: the group as the station re-forms it: the leader holds the anchor (it stands, and
  is kept clear of), the followers start in a random shape around it and re-form for a
  sequence of 1-4 new directions of travel, each turned uniformly in [-180, 180) degrees from
  the last (goals behind, to the side, sharp turns), each into a random shape; a stage starts
  where the last ended.

Prints one JSON object: per kind and mode the trials (for ``turns``, stages too), collisions
(pairs closer than 2R), deadlocks, trials that did not finish, time to re-form (median, p95,
s, per stage), the smallest separation seen (m), and for ``reshape`` how many trials met
CAPT's condition and the collisions among those (for ``capt``, 0 is the theorem).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from multiprocessing import Pool
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fleetd.formation.auction import assign_slots  # noqa: E402
from fleetd.formation.reforming import ReformParams, capt_condition, plan_reform  # noqa: E402
from fleetd.formation.shapes import SHAPES  # noqa: E402

MODES = ("yield", "capt", "guarded")


RADIUS_M = ReformParams().radius_m


def _closest(p: np.ndarray) -> float:
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    return float(d[np.triu_indices(len(p), 1)].min())


def _rotate(p: np.ndarray, theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return p @ np.array([[c, s], [-s, c]])


def random_reforming(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(starts, slots), world metres."""
    n = int(rng.integers(4, 13))
    names = list(SHAPES)
    heading = rng.uniform(-math.pi, math.pi)
    goal_shape = SHAPES[names[rng.integers(len(names))]]
    slots = _rotate(goal_shape.slots(n, 2.0), heading + rng.uniform(-math.pi / 2, math.pi / 2)) \
        + rng.uniform(-4, 4, 2)
    if rng.random() < 0.2:
        starts = rng.uniform(-5, 5, (n, 2))
        while _closest(starts) < 2 * RADIUS_M:        # robots cannot start inside each other
            starts = rng.uniform(-5, 5, (n, 2))
    else:
        start_shape = SHAPES[names[rng.integers(len(names))]]
        starts = _rotate(start_shape.slots(n, 2.0), heading) + rng.uniform(-0.3, 0.3, (n, 2))
    return starts, slots


def random_turns(rng: np.random.Generator) -> tuple[np.ndarray, list[np.ndarray]]:
    """(starts with the leader first at the origin, the followers' slots of each stage)."""
    n = int(rng.integers(4, 13))
    names = list(SHAPES)
    heading = rng.uniform(-math.pi, math.pi)
    start = _rotate(SHAPES[names[rng.integers(len(names))]].slots(n, 2.0), heading)
    start[1:] += rng.uniform(-0.3, 0.3, (n - 1, 2))
    stages = []
    for _ in range(int(rng.integers(1, 5))):
        heading += rng.uniform(-math.pi, math.pi)
        stages.append(_rotate(SHAPES[names[rng.integers(len(names))]].slots(n, 2.0), heading)[1:])
    return start, stages


def _reshape_trial(args) -> dict:
    (starts, slots), params = args
    held = capt_condition(starts, slots[assign_slots(starts, slots)[0]], params.radius_m)
    out = {"held": held}
    for mode in MODES:
        r = plan_reform(starts, slots, params, mode=mode)
        out[mode] = (r.collisions, r.deadlock, r.arrived, r.time_s, r.min_separation_m)
    return out


def _turns_trial(args) -> dict:
    (start, stages), params = args
    out = {}
    for mode in MODES:
        pos, rows = start, []
        for slots in stages:
            r = plan_reform(pos, slots, params, mode=mode, fixed=1)
            rows.append((r.collisions, r.deadlock, r.arrived, r.time_s, r.min_separation_m))
            if not r.arrived:
                break
            pos = np.vstack([pos[:1], slots[r.assignment[1:]]])
        out[mode] = rows
    return out


def _row(trials: int, stages: list[tuple], extra: dict | None = None) -> dict:
    times = [t for _, _, ok, t, _ in stages if ok]
    return {"trials": trials, "stages": len(stages), "collisions": sum(c for c, *_ in stages),
            "deadlocks": sum(bool(d) for _, d, *_ in stages), "unfinished": sum(not ok for _, _, ok, *_ in stages),
            "time_s_median": round(float(np.median(times)), 2) if times else None,
            "time_s_p95": round(float(np.percentile(times, 95)), 2) if times else None,
            "min_separation_m": round(float(min(s for *_, s in stages)), 3), **(extra or {})}


def run(trials: int, seed: int, params: ReformParams, workers: int = 2) -> dict:
    rng = np.random.default_rng(seed)
    reshapes = [random_reforming(rng) for _ in range(trials)]
    turns = [random_turns(rng) for _ in range(trials)]
    with Pool(workers) as pool:
        a = pool.map(_reshape_trial, [(c, params) for c in reshapes], chunksize=8)
        b = pool.map(_turns_trial, [(c, params) for c in turns], chunksize=4)
    held = [t["held"] for t in a]
    out: dict = {"reshape": {}, "turns": {}}
    for mode in MODES:
        rows = [t[mode] for t in a]
        out["reshape"][mode] = _row(trials, rows, {
            "capt_condition_held": int(sum(held)),
            "collisions_where_capt_condition_held": sum(r[0] for r, ok in zip(rows, held) if ok)})
        out["turns"][mode] = _row(trials, [stage for t in b for stage in t[mode]])
    out["params"] = {"speed_mps": params.speed_mps, "safety_m": params.safety_m, "radius_m": params.radius_m,
                     "goal_tol_m": params.goal_tol_m, "dt_s": params.dt_s, "seed": seed}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--workers", type=int, default=2, help="processes (the trials are independent)")
    args = ap.parse_args()
    print(json.dumps(run(args.trials, args.seed, ReformParams(dt_s=0.05), args.workers)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
