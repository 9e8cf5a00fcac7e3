"""``fleetd plan ...``: planning tools.

``fleetd plan movingai MAP.map MAP.map.scen [--planner NAME] [--landmarks K] [--table] [--limit N]``
solves the benchmark's problems with a grid planner, prints every problem whose length
differs from the optimal one by more than 1e-4, the median and p95 query time and node
expansions, and ends with ``N passed, M failed`` (exit 1 if any failed, 2 on unreadable
input).  ``jump_point`` is guided by K landmarks (differential heuristic, default 2 as the station's; the
one-off table is timed and printed apart from the queries); ``--table`` reads its scans from
the JPS+ jump table, as the station does.
"""
from __future__ import annotations

import argparse
import sys
import time


def main(argv: list[str]) -> int:
    from fleetd.config.station import PlanningConfig
    from fleetd.planning.grid_search import GRID_PLANNERS

    ap = argparse.ArgumentParser(prog="fleetd plan", description="Grid planning tools.")
    sub = ap.add_subparsers(dest="tool", required=True)
    mai = sub.add_parser("movingai", help="solve a Moving AI benchmark scenario file and check the lengths")
    mai.add_argument("map")
    mai.add_argument("scen")
    mai.add_argument("--planner", default="jump_point", choices=sorted(GRID_PLANNERS))
    mai.add_argument("--landmarks", type=int, default=PlanningConfig().landmarks,
                     help="jump_point: landmarks of the differential heuristic (0: octile only); "
                          "default the station's, %(default)s")
    mai.add_argument("--table", action="store_true",
                     help="jump_point: read the scans from the JPS+ jump table, as the station does (built once "
                          "per map, timed apart)")
    mai.add_argument("--limit", type=int, help="at most this many problems, spread evenly over the file")
    args = ap.parse_args(argv)

    import numpy as np

    from fleetd.planning.grid_search import PlanningError, PlanningGrid
    from fleetd.datasets.movingai import load

    try:
        blocked, problems = load(args.map, args.scen)
    except (OSError, ValueError) as exc:
        print(f"fleetd plan movingai: {exc}", file=sys.stderr)
        return 2
    if args.limit is not None and 0 < args.limit < len(problems):
        idx = np.linspace(0, len(problems) - 1, args.limit).round().astype(int)
        problems = [problems[i] for i in idx]
    if args.landmarks < 0:
        print("fleetd plan movingai: --landmarks must be >= 0", file=sys.stderr)
        return 2
    grid = PlanningGrid.from_blocked(blocked)
    planner = GRID_PLANNERS[args.planner]()
    if args.planner == "jump_point" and args.landmarks:
        planner.landmarks = args.landmarks
        # Compile the table's Dijkstra outside the timing, on a tiny grid (landmarks(0) would
        # return before running it, and compilation landed inside the figure: ~0.75 s).
        PlanningGrid.from_blocked(np.zeros((4, 4), np.uint8)).landmarks(1)
        t0 = time.perf_counter()
        grid.landmarks(args.landmarks)
        print(f"{args.landmarks} landmarks: table in {(time.perf_counter() - t0) * 1000:.0f} ms (once per map)")
    if args.table:
        if args.planner != "jump_point":
            print("fleetd plan movingai: --table is for --planner jump_point", file=sys.stderr)
            return 2
        planner.table = True
        PlanningGrid.from_blocked(np.zeros((4, 4), np.uint8)).jump_table()   # compile outside the timing
        t0 = time.perf_counter()
        grid.jump_table()
        print(f"jump table in {(time.perf_counter() - t0) * 1000:.1f} ms (once per map)")
    if problems:   # compile (first use) outside the timings
        try:
            planner.search(grid, problems[0].start, problems[0].goal)
        except PlanningError:
            pass
    times, expansions, failed = [], [], 0
    for k, p in enumerate(problems):
        t0 = time.perf_counter()
        try:
            path = planner.search(grid, p.start, p.goal)
            length, exp = path.length, path.expansions
        except PlanningError as exc:
            length, exp = float("nan"), 0
            print(f"problem {k} (bucket {p.bucket}) {p.start}->{p.goal}: {exc.code}: {exc}")
        times.append(time.perf_counter() - t0)
        expansions.append(exp)
        if not abs(length - p.optimal) <= 1e-4:
            failed += 1
            print(f"problem {k} (bucket {p.bucket}) {p.start}->{p.goal}: length {length:.6f}, optimal {p.optimal:.6f}")
    if times:
        ms = np.array(times) * 1000.0
        print(f"{args.planner} on {blocked.shape[1]}x{blocked.shape[0]}: query median {np.median(ms):.3f} ms, "
              f"p95 {np.percentile(ms, 95):.3f} ms; expansions median {np.median(expansions):.0f}, "
              f"p95 {np.percentile(expansions, 95):.0f}")
    print(f"{len(problems) - failed} passed, {failed} failed")
    return 1 if failed else 0
