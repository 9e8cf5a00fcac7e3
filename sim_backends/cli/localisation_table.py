"""``fleet-sim compare-localisation``: S11's inverse-variance fusion beside the EKF in the shipped
scenarios, with the drone's camera fixes on and off (headless runs, in parallel processes).

Prints one row per scenario, estimator and camera setting: the mission's outcome, every robot's
RMS position and heading error against the simulator's truth over the run, and the formation
error; then the rows as JSON.  docs/localisation.md quotes it.
"""
from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from itertools import product

SCENARIOS = ("default", "waypoints_ae", "reform_gap", "reform_gap_8", "rock_field")
ESTIMATORS = ("inverse_variance", "ekf")


def _one(job: tuple[str, str, bool]) -> dict:
    from sim_backends.config.scenario import load_scenario
    from sim_backends.runtime.inprocess import InProcessRuntime

    name, estimator, camera = job
    m = InProcessRuntime(load_scenario(name), estimator=estimator, camera_fixes=camera).run()
    return {"scenario": name, "estimator": estimator, "camera_fixes": camera, "success": m.success,
            "collisions": m.collisions, "localisation_rms_m": round(m.localisation_rms_m, 3),
            "heading_rms_deg": round(m.localisation_heading_rms_deg, 2),
            "formation_error_rms_m": round(m.formation_error_rms_m, 3)}


def compare(scenarios=SCENARIOS, workers: int = 2) -> list[dict]:
    jobs = list(product(scenarios, ESTIMATORS, (True, False)))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_one, jobs))


def print_table(rows: list[dict]) -> None:
    print(f"{'scenario':14s} {'estimator':17s} {'camera':6s} {'result':8s} {'position RMS':>13s} "
          f"{'heading RMS':>12s} {'formation RMS':>14s}")
    for r in rows:
        result = "success" if r["success"] else f"FAIL {r['collisions']}c"
        print(f"{r['scenario']:14s} {r['estimator']:17s} {'on' if r['camera_fixes'] else 'off':6s} {result:8s} "
              f"{r['localisation_rms_m']:>11.3f} m {r['heading_rms_deg']:>8.2f} deg {r['formation_error_rms_m']:>12.3f} m")
    print(json.dumps(rows))
