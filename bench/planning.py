"""Grid planners on the Moving AI maps (S6): query time and node expansions, 200 problems per map.

Ours: ``jump_point`` (the constrained A*) and ``astar``, both on compiled kernels, same
movement rules as the benchmark (8-connected, diagonal sqrt(2), no corner cutting).
Reference in the same run: ``pyastar2d`` (C++ A*, from PyPI), when installed (``.[bench]``);
it lets diagonal steps cut corners, so its paths can be shorter than the benchmark's optimum
and its search is not the same problem — its times are a speed reference only.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from fleetd.planning.grid_search import AStar, JumpPoint, PlanningGrid
from fleetd.planning.movingai import load

DATA = Path(__file__).resolve().parents[1].parent / "shared/data/movingai"
MAPS = ("den312d", "Boston_0_256", "random512-40-5")


def _time(fn, problems) -> tuple[np.ndarray, np.ndarray]:
    times, exps = [], []
    for p in problems:
        t0 = time.perf_counter()
        e = fn(p)
        times.append(time.perf_counter() - t0)
        exps.append(e)
    return np.array(times) * 1000.0, np.array(exps)


def run(per_map: int = 200) -> list[dict]:
    if not DATA.is_dir():
        return [{"figure": "grid planners on Moving AI maps", "value": "skipped", "unit": "",
                 "target": "", "reference": f"{DATA} absent", "reference_value": None, "ratio": None}]
    try:
        import pyastar2d
    except ImportError:
        pyastar2d = None
    rows = []
    for name in MAPS:
        blocked, problems = load(DATA / f"{name}.map", DATA / f"{name}.map.scen")
        idx = np.linspace(0, len(problems) - 1, min(per_map, len(problems))).round().astype(int)
        problems = [problems[i] for i in idx]
        grid = PlanningGrid.from_blocked(blocked)
        jps, astar = JumpPoint(), AStar()
        jps.search(grid, problems[0].start, problems[0].goal)     # compile outside the timings
        astar.search(grid, problems[0].start, problems[0].goal)
        jt, je = _time(lambda p: jps.search(grid, p.start, p.goal).expansions, problems)
        at, ae = _time(lambda p: astar.search(grid, p.start, p.goal).expansions, problems)
        rows += [
            {"figure": f"{name}: jump_point query time, median / p95", "value": f"{np.median(jt):.3f} / "
             f"{np.percentile(jt, 95):.3f}", "unit": "ms", "target": "<= 10 (random512)" if "random" in name else "",
             "reference": "our astar, median", "reference_value": round(float(np.median(at)), 3),
             "ratio": round(float(np.median(jt) / np.median(at)), 3)},
            {"figure": f"{name}: jump_point expansions, median / p95", "value": f"{np.median(je):.0f} / "
             f"{np.percentile(je, 95):.0f}", "unit": "nodes", "target": ">= 10x fewer than astar",
             "reference": "our astar, median", "reference_value": float(np.median(ae)),
             "ratio": round(float(np.median(je) / np.median(ae)), 4)},
        ]
        if pyastar2d is not None:
            weights = np.where(blocked > 0, np.inf, 1.0).astype(np.float32)
            pt, _ = _time(lambda p: (pyastar2d.astar_path(weights, p.start, p.goal, allow_diagonal=True), 0)[1],
                          problems)
            rows.append({"figure": f"{name}: jump_point median query time against pyastar2d (C++ A*, cuts corners)",
                         "value": round(float(np.median(jt)), 3), "unit": "ms", "target": "",
                         "reference": "pyastar2d.astar_path, median", "reference_value": round(float(np.median(pt)), 3),
                         "ratio": round(float(np.median(jt) / np.median(pt)), 3)})
    return rows
