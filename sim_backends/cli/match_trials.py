"""``fleet-sim match-trials``: map matching (S5) over many random worlds with known transforms.

Each trial draws a world, the drone's map of part of it and a leader's lidar map in its own
frame (`sim_backends.models.map_pairs`), matches them (`fleetd.mapping.map_matching`) and
sorts the outcome by how much the maps overlap: **right** (error ≤ 0.2 m RMS over the local
map and ≤ 1°), **wrong** (answered, outside those bounds) or **refused**.  Prints a table
and one JSON line; the README and docs/slam.md quote it.
"""
from __future__ import annotations

import json
import time

import numpy as np

BINS = ((0.0, 0.25), (0.25, 0.5), (0.5, 0.75), (0.75, 1.01))


def run_trials(worlds: int, seed: int) -> dict:
    from fleetd.mapping.map_matching import MapMatchRefused, match_maps
    from sim_backends.models.map_pairs import map_pair, transform_error

    rng = np.random.default_rng(seed)
    rows = {b: {"right": 0, "wrong": 0, "refused": 0, "errors_m": [], "errors_deg": []} for b in BINS}
    times = []
    for _ in range(worlds):
        pair = map_pair(rng)
        row = next(r for b, r in rows.items() if b[0] <= pair.overlap < b[1])
        t0 = time.perf_counter()
        try:
            found = match_maps(pair.local, pair.glob)
        except MapMatchRefused:
            row["refused"] += 1
            continue
        finally:
            times.append(time.perf_counter() - t0)
        err_m, err_deg = transform_error(found.transform, pair.truth, pair.local)
        row["right" if err_m <= 0.2 and err_deg <= 1.0 else "wrong"] += 1
        row["errors_m"].append(err_m)
        row["errors_deg"].append(err_deg)
    out = {"worlds": worlds, "seed": seed, "match_ms_median": round(1e3 * float(np.median(times)), 1), "bins": []}
    for (lo, hi), r in rows.items():
        n = r["right"] + r["wrong"] + r["refused"]
        out["bins"].append({"overlap": f"{lo:.2f}-{min(hi, 1.0):.2f}", "from": lo, "trials": n, "right": r["right"],
                            "wrong": r["wrong"], "refused": r["refused"],
                            "median_error_m": round(float(np.median(r["errors_m"])), 3) if r["errors_m"] else None,
                            "median_error_deg": round(float(np.median(r["errors_deg"])), 2) if r["errors_deg"] else None})
    big = [b for b in out["bins"] if b["from"] >= 0.5]
    n_big = sum(b["trials"] for b in big)
    out["success_rate_overlap_half"] = round(sum(b["right"] for b in big) / n_big, 3) if n_big else None
    out["wrong_answers"] = sum(b["wrong"] for b in out["bins"])
    return out


def print_trials(out: dict) -> None:
    print(f"map matching (S5) over {out['worlds']} random worlds, seed {out['seed']}:")
    print(f"{'overlap':>10} {'trials':>7} {'right':>6} {'wrong':>6} {'refused':>8} {'median error':>16}")
    for b in out["bins"]:
        err = f"{b['median_error_m']} m {b['median_error_deg']} deg" if b["median_error_m"] is not None else "-"
        print(f"{b['overlap']:>10} {b['trials']:>7} {b['right']:>6} {b['wrong']:>6} {b['refused']:>8} {err:>16}")
    print(f"right where the maps overlap by half or more: {out['success_rate_overlap_half']:.1%}; "
          f"wrong answers: {out['wrong_answers']}; {out['match_ms_median']} ms per match (median)")
    print(json.dumps(out))
