"""Monte-Carlo check of re-forming (S12): ``python experiments/reform_montecarlo.py [--trials 1000] [--seed 12]``.

Each trial takes 4-12 robots from one formation to another: a random shape of
`fleetd.formation.shapes` (2 m spacing) at a random heading, each robot up to 0.3 m off its
slot, to another random shape turned up to 90 degrees and moved up to 4 m; one trial in five
starts instead from positions scattered over a square (some closer than CAPT's 2√2·R).  Every
trial is re-formed in both modes of `fleetd.formation.reforming` (the auction's assignment in
both): ``yield`` (the thesis's rule) and ``capt`` (falls back to ``yield`` where its condition
does not hold).  Prints one JSON object: for each mode the trials, collisions (pairs closer
than 2R), deadlocks, trials that did not finish, time to re-form (median, p95, s) and the
smallest separation seen (m), and how many trials met CAPT's condition and the collisions
among those (for ``capt``, 0 is the theorem).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fleetd.formation.auction import assign_slots  # noqa: E402
from fleetd.formation.reforming import ReformParams, capt_condition, plan_reform  # noqa: E402
from fleetd.formation.shapes import SHAPES  # noqa: E402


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
    else:
        start_shape = SHAPES[names[rng.integers(len(names))]]
        starts = _rotate(start_shape.slots(n, 2.0), heading) + rng.uniform(-0.3, 0.3, (n, 2))
    return starts, slots


def run(trials: int, seed: int, params: ReformParams) -> dict:
    rng = np.random.default_rng(seed)
    cases = [random_reforming(rng) for _ in range(trials)]
    held = [capt_condition(starts, slots[assign_slots(starts, slots)[0]], params.radius_m) for starts, slots in cases]
    out = {}
    for mode in ("yield", "capt"):
        times, seps, collisions, deadlocks, unfinished, held_collisions = [], [], 0, 0, 0, 0
        for (starts, slots), ok in zip(cases, held):
            r = plan_reform(starts, slots, params, mode=mode)
            collisions += r.collisions
            held_collisions += r.collisions if ok else 0
            deadlocks += r.deadlock
            unfinished += not r.arrived
            if r.arrived:
                times.append(r.time_s)
            seps.append(r.min_separation_m)
        out[mode] = {"trials": trials, "collisions": collisions, "deadlocks": deadlocks, "unfinished": unfinished,
                     "time_s_median": round(float(np.median(times)), 2) if times else None,
                     "time_s_p95": round(float(np.percentile(times, 95)), 2) if times else None,
                     "min_separation_m": round(float(min(seps)), 3),
                     "capt_condition_held": int(sum(held)), "collisions_where_capt_condition_held": held_collisions}
    out["params"] = {"speed_mps": params.speed_mps, "safety_m": params.safety_m, "radius_m": params.radius_m,
                     "goal_tol_m": params.goal_tol_m, "dt_s": params.dt_s, "seed": seed}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=12)
    args = ap.parse_args()
    print(json.dumps(run(args.trials, args.seed, ReformParams())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
