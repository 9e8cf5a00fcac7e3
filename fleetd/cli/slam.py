"""``fleetd slam run LOG --out DIR``: the station's lidar SLAM (S4) on a recorded CARMEN log.

Reads the log's FLASER scans (plain or .gz), makes the odometry, runs `GraphSlam` with a
progress bar, and writes into DIR:

- ``trajectory.tum``: the SLAM pose of every scan (TUM format; the timestamp is the FLASER
  line's last field), ``odometry.tum`` (the odometry alone) and ``reference.tum`` (the log's
  pose fields) for `evo_rpe` / `evo_ape`;
- ``map.png`` + ``map.yaml``: the log-odds map at the optimised poses (ROS map_server);
- ``report.json``: the settings (noise model, seed, parameters), the scores against the
  reference for SLAM and odometry alone (RPE 1 and 10 scans apart, ATE; by `evo`, unless
  ``--no-score``), the loop closures, and the processing time per scan (median, p95) beside
  the log's own duration.

Odometry: ``--odometry synthetic`` (the default) takes the increments between the log's
reference poses (in "corrected" logs, the published offline correction) and adds the seeded
noise model ``--noise`` (`fleetd.slam.odometry_noise.OdometryNoise`; ``--noise
translation=0.05,heading=1.5,rotation=0.02,bias=0.3`` are the defaults, any subset may be
given); ``--odometry logged`` uses the lines' odometry fields as they are (raw logs).
Exit 2 on bad input (the log, a flag), 0 otherwise.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, fields, replace
from pathlib import Path

import numpy as np

NOISE_KEYS = {"translation": "translation_frac", "heading": "heading_deg_per_m",
              "rotation": "rotation_frac", "bias": "bias_deg_per_m"}


def parse_noise(text: str):
    """``key=value,...`` over translation, heading, rotation, bias into an `OdometryNoise`."""
    from fleetd.slam.odometry_noise import OdometryNoise

    noise = OdometryNoise()
    if text.strip().lower() == "none":
        return OdometryNoise(0.0, 0.0, 0.0, 0.0)
    for item in filter(None, (t.strip() for t in text.split(","))):
        key, _, value = item.partition("=")
        if key not in NOISE_KEYS:
            raise ValueError(f"--noise: unknown key {key!r} (allowed: {', '.join(NOISE_KEYS)}, or 'none')")
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"--noise: {key}={value!r} is not a number") from None
        if key != "bias" and number < 0:
            raise ValueError(f"--noise: {key} must be >= 0 (got {number})")
        noise = replace(noise, **{NOISE_KEYS[key]: number})
    return noise


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="fleetd slam", description="Lidar SLAM (S4) on recorded logs.")
    sub = ap.add_subparsers(dest="tool", required=True)
    run = sub.add_parser("run", help="SLAM on a CARMEN log: trajectory, map and scores")
    run.add_argument("log", help="CARMEN log with FLASER lines (plain or .gz)")
    run.add_argument("--out", required=True, help="output folder (created)")
    run.add_argument("--odometry", choices=("synthetic", "logged"), default="synthetic",
                     help="synthetic: the reference's increments plus --noise (default); logged: the odometry fields")
    run.add_argument("--noise", default="", help="noise model, e.g. translation=0.05,heading=1.5,rotation=0.02,bias=0.3")
    run.add_argument("--seed", type=int, default=1, help="the noise model's seed (default 1)")
    run.add_argument("--range-max", type=float,
                     help="readings at or beyond this (m) mean no return (default: just under the log's largest)")
    run.add_argument("--no-score", action="store_true", help="do not score against the log's pose fields")
    run.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    try:
        noise = parse_noise(args.noise)
    except ValueError as exc:
        print(f"fleetd slam: {exc}", file=sys.stderr)
        return 2
    return run_log(args, noise)


def run_log(args, noise) -> int:
    from tqdm import tqdm

    from fleetd.datasets import carmen
    from fleetd.datasets.trajectory_files import write_map_server, write_tum
    from fleetd.slam.graph_slam import GraphSlam, SlamParams
    from fleetd.slam.odometry_noise import integrate, noisy_increments
    from fleetd.slam.se2 import between

    try:
        scans = carmen.load(args.log)
    except (OSError, ValueError) as exc:
        print(f"fleetd slam: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    reference = [s.pose for s in scans]
    stamps = [s.timestamp_s for s in scans]
    if args.odometry == "synthetic":
        increments = noisy_increments(reference, noise, np.random.default_rng(args.seed))
    else:
        logged = [s.odometry for s in scans]
        increments = [between(a, b) for a, b in zip(logged, logged[1:])]
    largest = max(float(np.nanmax(s.ranges_m)) for s in scans)
    range_max = args.range_max if args.range_max else largest - 0.5
    params = SlamParams()
    slam = GraphSlam(params, start=reference[0])
    times = []
    with tqdm(total=len(scans), unit="scan", desc="slam", disable=args.no_progress, file=sys.stderr) as bar:
        for k, scan in enumerate(scans):
            t0 = time.perf_counter()
            slam.add(increments[k - 1] if k else (0.0, 0.0, 0.0), scan.angles_rad, scan.ranges_m, range_max)
            times.append(time.perf_counter() - t0)
            bar.update()
            bar.set_postfix(loops=slam.loops_accepted, refresh=False)
    estimate = slam.trajectory()
    odometry = integrate(reference[0], increments)
    write_tum(out / "trajectory.tum", estimate, stamps)
    write_tum(out / "odometry.tum", odometry, stamps)
    write_tum(out / "reference.tum", reference, stamps)
    grid = slam.occupancy()
    write_map_server(out, grid.occupied(), grid.free(), grid.res_m, grid.x0_m, grid.y0_m)
    duration = stamps[-1] - stamps[0]
    report = {
        "log": str(args.log), "scans": len(scans), "keyframes": len(slam.keyframes),
        "log_duration_s": round(duration, 1), "range_max_m": range_max,
        "odometry": args.odometry, "seed": args.seed,
        "noise": asdict(noise) if args.odometry == "synthetic" else None,
        "noise_text": noise.describe() if args.odometry == "synthetic" else "the log's odometry fields",
        "loops_accepted": slam.loops_accepted, "loops_refused": slam.loops_refused,
        "time_per_scan_ms": {"median": round(1e3 * float(np.median(times)), 1),
                             "p95": round(1e3 * float(np.percentile(times, 95)), 1)},
        "processing_s": round(sum(times), 1),
        "real_time_ratio": round(duration / max(sum(times), 1e-9), 1),
        "params": _params_dict(params),
    }
    if not args.no_score:
        from fleetd.slam.evaluation import score

        try:
            report["scores"] = {"slam": score(reference, estimate, stamps).as_dict(),
                                "odometry": score(reference, odometry, stamps).as_dict()}
        except ImportError:
            print("fleetd slam: scoring needs the evo package (pip install 'fleetd[eval]'); "
                  "use --no-score to skip it", file=sys.stderr)
            return 2
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    _print_report(report, out)
    return 0


def _params_dict(params) -> dict:
    out = {}
    for f in fields(params):
        v = getattr(params, f.name)
        out[f.name] = _params_dict(v) if hasattr(v, "__dataclass_fields__") else (
            round(v, 6) if isinstance(v, float) else v)
    return out


def _print_report(r: dict, out: Path) -> None:
    print(f"{r['scans']} scans, {r['keyframes']} keyframes, {r['loops_accepted']} loop closures "
          f"({r['loops_refused']} refused); odometry: {r['noise_text']}, seed {r['seed']}")
    for name, s in r.get("scores", {}).items():
        print(f"  {name:9s} RPE1 {s['rpe1_m']:.3f} m {s['rpe1_deg']:.2f} deg   "
              f"RPE10 {s['rpe10_m']:.3f} m {s['rpe10_deg']:.2f} deg   ATE {s['ate_rmse_m']:.3f} m")
    t = r["time_per_scan_ms"]
    print(f"  time per scan {t['median']} ms median, {t['p95']} ms p95; {r['processing_s']} s for a "
          f"{r['log_duration_s']} s log ({r['real_time_ratio']}x real time, one core)")
    print(f"  wrote {out}/trajectory.tum, map.png, map.yaml, report.json")
