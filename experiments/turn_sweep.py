"""Closed-loop check of keeping formation (S14) and re-forming (S12) through turns:
``python experiments/turn_sweep.py [--trials 100] [--seed 100] [--jobs 2] [--station-set KEY=VALUE]``.

Where `reform_montecarlo.py` checks the re-forming rule on its own, this runs whole missions
in-process (`sim_backends.runtime.inprocess`: the simulated robots' dynamics and noisy sensors,
every agent's localisation and control laws, the station), so that keeping formation while the
leader turns is checked too.  Each trial draws a world of its own:

* 4-12 robots on open ground, starting in a random shape of `fleetd.formation.shapes`
  (``spacing_m`` 2 m) facing east, the leader at the origin with a lidar;
* 3-5 goals, each leg 6-14 m long and turned uniformly in [-180, 180) degrees from the last
  (goals behind, to the side, sharp turns);
* the shape to keep drawn from wedge, column, line, grid and diamond; the station's defaults
  otherwise (``reform_mode = "guarded"``, ``reform_turn_deg = 60``, formation frame ``leader``),
  or what ``--station-set`` says (dotted keys, e.g. ``mission.reform_turn_deg=180``: no re-form
  at a turn).

Prints one JSON object: per trial the robots, shape, turns (deg), success, collisions, the least
robot-robot clearance (m, between hulls), the formation error RMS (m), simulated and wall time;
and over all trials the totals.  A trial is a success when every goal is reached in the time
limit with no collision.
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

from fleetd.formation.shapes import shape  # noqa: E402
from sim_backends.config.scenario import Scenario  # noqa: E402
from sim_backends.runtime.inprocess import InProcessRuntime  # noqa: E402

SHAPES = ("wedge", "column", "line", "grid", "diamond")
SPACING_M = 2.0
LEADER_SPEED_MPS = 0.5


def random_scenario(seed: int) -> tuple[Scenario, dict]:
    """One trial's scenario, and what was drawn (for the report)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 13))
    start_shape, keep_shape = str(rng.choice(SHAPES)), str(rng.choice(SHAPES))
    slots = shape(start_shape).slots(n, SPACING_M)
    robots = [{"id": f"r{k + 1}", "pose": [float(x), float(y), 0.0]} for k, (x, y) in enumerate(slots)]
    robots[0].update(role="leader", lidar={"beams": 360, "range_max_m": 12.0, "rate_hz": 10})
    heading, here, goals, turns = 0.0, np.zeros(2), [], []
    for _ in range(int(rng.integers(3, 6))):
        turn = rng.uniform(-math.pi, math.pi)
        heading += turn
        here = here + rng.uniform(6.0, 14.0) * np.array([math.cos(heading), math.sin(heading)])
        goals.append([round(float(here[0]), 2), round(float(here[1]), 2)])
        turns.append(round(math.degrees(turn)))
    pts = np.array([r["pose"][:2] for r in robots] + goals)
    margin = 8.0 + n * SPACING_M      # room for a column of n trailing behind any goal
    bounds = [float(pts[:, 0].min() - margin), float(pts[:, 1].min() - margin),
              float(pts[:, 0].max() + margin), float(pts[:, 1].max() + margin)]
    legs = sum(math.dist(a, b) for a, b in zip([[0.0, 0.0]] + goals, goals))
    scenario = Scenario.model_validate({
        "scenario": {"name": f"turn_sweep_{seed}", "description": "experiments/turn_sweep.py", "seed": seed,
                     "time_limit_s": round(legs / LEADER_SPEED_MPS * 3 + 60 * len(goals))},
        "world": {"bounds_m": bounds},
        "robots": robots,
        "mission": {"goals_m": goals, "formation": keep_shape, "spacing_m": SPACING_M,
                    "leader_speed_mps": LEADER_SPEED_MPS}})
    return scenario, {"seed": seed, "robots": n, "start_shape": start_shape, "shape": keep_shape, "turns_deg": turns}


def trial(seed: int, overrides: dict | None = None) -> dict:
    scenario, drawn = random_scenario(seed)
    m = InProcessRuntime(scenario, with_drone=False, station_overrides=overrides).run()
    return {**drawn, "success": m.success, "goals": f"{m.goals_reached}/{m.goals_total}", "collisions": m.collisions,
            "min_robot_clearance_m": round(m.min_robot_clearance_m, 3),
            "formation_error_rms_m": round(m.formation_error_rms_m, 3), "final_state": m.final_state,
            "sim_time_s": round(m.sim_time_s, 1), "wall_time_s": round(m.wall_time_s, 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--seed", type=int, default=100, help="the first trial's seed; trial k has seed + k")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--station-set", action="append", default=[], metavar="KEY=VALUE",
                    help="a station config key for every trial, dotted, the value JSON or a word")
    args = ap.parse_args()
    overrides = {}
    for item in args.station_set:
        key, _, value = item.partition("=")
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key] = value
    seeds = range(args.seed, args.seed + args.trials)
    with Pool(args.jobs) as pool:
        trials = pool.starmap(trial, [(seed, overrides) for seed in seeds], chunksize=1)
    clearances = [t["min_robot_clearance_m"] for t in trials]
    summary = {"station_set": overrides, "trials": len(trials), "succeeded": sum(t["success"] for t in trials),
               "collisions": sum(t["collisions"] for t in trials),
               "trials_with_collisions": sum(t["collisions"] > 0 for t in trials),
               "least_clearance_m": min(clearances), "median_clearance_m": float(np.median(clearances)),
               "robots": [min(t["robots"] for t in trials), max(t["robots"] for t in trials)],
               "turns_beyond_135_deg": sum(abs(a) > 135 for t in trials for a in t["turns_deg"])}
    print(json.dumps({"summary": summary, "trials": trials}, indent=1))
    return 0 if summary["succeeded"] == summary["trials"] else 1


if __name__ == "__main__":
    sys.exit(main())
