"""`jump_point`'s variants alone, without A* between them: ``python experiments/jps_variants.py
[--problems 200] [--counts 1,2,4,8]``.

On the benchmark's maps (den312d, Boston_0_256 and random512-40-5 from ../shared/data/movingai,
and the generated rooms and maze), the same problems as `bench.planning`: scanning cell by
cell, scanning 64 cells a word and on the JPS+ table, each with 16 landmarks and with the
octile distance only (and with ``--counts``, the table with each of those landmark counts),
interleaved problem by problem over 3 passes, every length checked against the optimum.
Prints one line a map: the median query time (ms) of each and the median expansions, and the
16 landmarks' table's build time (best of 3) and size.  The benchmark
(`bench.run --only planning`) runs our A* between these, whose buffers evict the caches; this
shows the variants as a station runs them, one after another on a warm grid.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # the checkout's bench package

from bench.planning import DATA, _interleaved, _maps  # noqa: E402
from fleetd.planning.grid_search import JumpPoint, PlanningGrid  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=200)
    ap.add_argument("--counts", default="", help="landmark counts to run on the table too, e.g. 1,2,4,8")
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"jps_variants: the Moving AI maps are not there: {DATA} (../shared/data)", file=sys.stderr)
        return 2
    counts = [int(k) for k in args.counts.split(",") if k.strip()]
    for name, blocked, problems in _maps(args.problems):
        PlanningGrid.from_blocked(np.zeros((4, 4), np.uint8)).landmarks(1)    # compile outside the timings
        builds = []
        for _ in range(3):
            grid = PlanningGrid.from_blocked(blocked)
            t0 = time.perf_counter()
            lm = grid.landmarks(16)
            builds.append(time.perf_counter() - t0)
        grid.jump_table(), grid.bitboards
        methods = {"cells+16": JumpPoint(landmarks=16, blocks=False), "blocks+16": JumpPoint(landmarks=16),
                   "table+16": JumpPoint(landmarks=16, table=True), "cells": JumpPoint(blocks=False),
                   "blocks": JumpPoint(), "table": JumpPoint(table=True)}
        methods.update({f"table+{k}": JumpPoint(landmarks=k, table=True) for k in counts})
        for m in methods.values():       # compile outside the timings
            m.search(grid, problems[0].start, problems[0].goal)
        times, exps, wrong = _interleaved(methods, grid, problems)
        print(f"{name}: " + "  ".join(f"{n} {np.median(times[n]):.4f} ms ({np.median(exps[n]):.0f})"
                                      for n in methods) + (f"  WRONG {len(wrong)}" if wrong else "")
              + f"  | 16 landmarks: built in {1e3 * min(builds):.0f} ms (best of 3), {lm.nbytes / 1e6:.1f} MB")
        if wrong:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
