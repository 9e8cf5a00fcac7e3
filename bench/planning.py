"""Grid planners on the Moving AI maps (S6): query time and node expansions, 200 problems per map.

Ours: ``jump_point`` (the constrained A*, guided by a 16-landmark differential heuristic,
and without it) and ``astar`` (octile), all on compiled kernels, same movement rules as the
benchmark (8-connected, diagonal sqrt(2), no corner cutting).  The landmark table is built
once per map and timed apart.
Reference in the same run: ``pyastar2d`` (C++ A*, from PyPI), when installed (``.[bench]``);
it lets diagonal steps cut corners, so its paths can be shorter than the benchmark's optimum
and its search is not the same problem — its times are a speed reference only.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from bench.precondition import PreconditionFailed
from fleetd.planning.grid_search import AStar, JumpPoint, PlanningGrid
from fleetd.datasets.movingai import load

DATA = Path(__file__).resolve().parents[1].parent / "shared/data/movingai"
MAPS = ("den312d", "Boston_0_256", "random512-40-5")
LANDMARKS = 16
REPLAN_TRIALS = 20


def _time(fn, problems) -> tuple[np.ndarray, np.ndarray]:
    times, exps = [], []
    for p in problems:
        t0 = time.perf_counter()
        e = fn(p)
        times.append(time.perf_counter() - t0)
        exps.append(e)
    return np.array(times) * 1000.0, np.array(exps)


def replan_1000(rng: np.random.Generator, trials: int = 20) -> dict[str, float]:
    """Re-plans on a 1000x1000 grid (10 % random blocks), the robot a quarter of the way along:
    after a 30-cell obstacle lands on the route, and after one lands off it.  Median and p95 ms
    (``<key>_p95``) of ``jump_point`` searching afresh (octile only, and guided by the landmark
    table of the map as it was before the obstacle) and of ``dstar_lite`` repairing its search
    (the grid's buffers and the diff of the cells are inside the timings), and of each first
    plan; ``wrong``: re-plans whose length differs from the fresh octile search's (all optimal)."""
    from fleetd.planning.dstar_lite import IncrementalSearch
    from fleetd.planning.grid_search import NoPath

    t: dict[str, list[float]] = {k: [] for k in ("jps_first", "jps_on", "jps_off", "dsl_first", "dsl_on", "dsl_off",
                                                 "jpl_on", "jpl_off")}
    found = wrong = 0
    goal = (997, 997)

    def timed(key, fn):
        t0 = time.perf_counter()
        try:
            out = fn()
        except NoPath:
            out = None
        t[key].append(time.perf_counter() - t0)
        return out

    for _ in range(trials):
        blocked = (rng.random((1000, 1000)) < 0.10).astype(np.uint8)
        blocked[0:5, 0:5] = 0
        blocked[-5:, -5:] = 0
        path = timed("jps_first", lambda: JumpPoint().search(PlanningGrid.from_blocked(blocked), (2, 2), goal))
        inc = IncrementalSearch()
        timed("dsl_first", lambda: inc.search(PlanningGrid.from_blocked(blocked), (2, 2), goal))
        here = path.cells[len(path.cells) // 4]
        r, c = path.cells[len(path.cells) // 2]
        on = blocked.copy()
        on[max(r - 15, 0):r + 15, max(c - 15, 0):c + 15] = 1         # a 30-cell obstacle on the route
        off = blocked.copy()
        off[850:880, 100:130] = 1                                     # and one far from it
        base = PlanningGrid.from_blocked(blocked)
        base.landmarks(LANDMARKS)       # the map's table, built when the map is (outside the timings)
        guided = JumpPoint(landmarks=LANDMARKS)
        g_off = timed("jpl_off", lambda: guided.search(PlanningGrid.from_blocked(off), here, goal, heuristic_grid=base))
        g_on = timed("jpl_on", lambda: guided.search(PlanningGrid.from_blocked(on | off), here, goal,
                                                      heuristic_grid=base))
        f_off = timed("jps_off", lambda: JumpPoint().search(PlanningGrid.from_blocked(off), here, goal))
        d_off = timed("dsl_off", lambda: inc.search(PlanningGrid.from_blocked(off), here, goal))
        a = timed("jps_on", lambda: JumpPoint().search(PlanningGrid.from_blocked(on | off), here, goal))
        b = timed("dsl_on", lambda: inc.search(PlanningGrid.from_blocked(on | off), here, goal))
        for fresh, others in ((f_off, (g_off, d_off)), (a, (g_on, b))):
            for other in others:
                if (fresh is None) != (other is None) or (fresh is not None and abs(fresh.length - other.length) > 1e-6):
                    wrong += 1
        found += a is not None
    out = {k: 1000 * float(np.median(v)) for k, v in t.items()}
    out.update({f"{k}_p95": 1000 * float(np.percentile(v, 95)) for k, v in t.items()})
    out["found"] = found / trials
    out["wrong"] = wrong
    return out


def run(per_map: int = 200) -> list[dict]:
    if not DATA.is_dir():
        raise PreconditionFailed(f"the Moving AI maps are not there: {DATA} (../shared/data, data/README.md)")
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
        jps, plain_jps, astar = JumpPoint(landmarks=LANDMARKS), JumpPoint(), AStar()
        PlanningGrid.from_blocked(np.zeros((4, 4), np.uint8)).landmarks(1)   # compile outside the timings
        t0 = time.perf_counter()
        grid.landmarks(LANDMARKS)
        table_ms = (time.perf_counter() - t0) * 1000.0
        for s in (jps, plain_jps, astar):
            s.search(grid, problems[0].start, problems[0].goal)
        jt, je = _time(lambda p: jps.search(grid, p.start, p.goal).expansions, problems)
        pt0, pe0 = _time(lambda p: plain_jps.search(grid, p.start, p.goal).expansions, problems)
        at, ae = _time(lambda p: astar.search(grid, p.start, p.goal).expansions, problems)
        rows += [
            {"key": f"{name}/jump_point_time", "figure": f"{name}: jump_point ({LANDMARKS} landmarks) query time, median / p95",
             "value": f"{np.median(jt):.3f} / {np.percentile(jt, 95):.3f}", "unit": "ms",
             "target": "<= 10 (random512)",
             "reference": "our astar, median", "reference_value": round(float(np.median(at)), 3),
             "ratio": round(float(np.median(jt) / np.median(at)), 3)},
            {"key": f"{name}/jump_point_expansions", "figure": f"{name}: jump_point ({LANDMARKS} landmarks) expansions, median / p95",
             "value": f"{np.median(je):.0f} / {np.percentile(je, 95):.0f}", "unit": "nodes",
             "target": ">= 10x fewer than astar", "reference": "our astar, median",
             "reference_value": float(np.median(ae)), "ratio": round(float(np.median(je) / np.median(ae)), 4)},
            {"key": f"{name}/octile_only", "figure": f"{name}: jump_point without landmarks (octile only), median query time / expansions",
             "value": f"{np.median(pt0):.3f} ms / {np.median(pe0):.0f}", "unit": "", "target": "",
             "reference": "our astar, median time", "reference_value": round(float(np.median(at)), 3),
             "ratio": round(float(np.median(pt0) / np.median(at)), 3)},
            {"key": f"{name}/landmark_table", "figure": f"{name}: the {LANDMARKS}-landmark table, once per map", "value": round(table_ms, 1),
             "unit": "ms", "target": "", "reference": "one jump_point query, median",
             "reference_value": round(float(np.median(jt)), 3), "ratio": round(table_ms / float(np.median(jt)), 1)},
        ]
        if pyastar2d is not None:
            weights = np.where(blocked > 0, np.inf, 1.0).astype(np.float32)
            pt, _ = _time(lambda p: (pyastar2d.astar_path(weights, p.start, p.goal, allow_diagonal=True), 0)[1],
                          problems)
            rows.append({"key": f"{name}/pyastar2d", "figure": f"{name}: jump_point median query time against pyastar2d (C++ A*, cuts corners)",
                         "value": round(float(np.median(jt)), 3), "unit": "ms", "target": "",
                         "reference": "pyastar2d.astar_path, median", "reference_value": round(float(np.median(pt)), 3),
                         "ratio": round(float(np.median(jt) / np.median(pt)), 3)})
    from fleetd.planning.dstar_lite import IncrementalSearch
    from fleetd.planning.route import GridRoutePlanner

    for search in (JumpPoint(), IncrementalSearch()):
        GridRoutePlanner(search).warm_up()     # compile outside the timings
    n = REPLAN_TRIALS
    rp = replan_1000(np.random.default_rng(5), n)
    for where in ("on", "off"):
        what = "lands on the route" if where == "on" else "lands off the route"
        for key, name, who in ((f"replan_{where}/dstar_lite", "dsl", "dstar_lite repairing"),
                               (f"replan_{where}/jump_point_landmarks", "jpl",
                                f"jump_point guided by the map's {LANDMARKS} landmarks")):
            rows.append({"key": key, "figure": f"1000x1000 grid (10 % blocked): re-plan after an obstacle {what}, {who}: "
                                               f"p95 of {n} (median {rp[f'{name}_{where}']:.1f} ms; {rp['found']:.0%} "
                                               f"found a way)",
                         "value": round(rp[f"{name}_{where}_p95"], 1), "unit": "ms", "target": "p95 <= 50 (issue 19)",
                         "reference": "jump_point searching afresh (octile only), p95",
                         "reference_value": round(rp[f"jps_{where}_p95"], 1),
                         "ratio": round(rp[f"{name}_{where}_p95"] / rp[f"jps_{where}_p95"], 3)})
    rows.append({"key": "first_plan/dstar_lite", "figure": "1000x1000 grid: first plan, dstar_lite, median",
                 "value": round(rp["dsl_first"], 1), "unit": "ms",
                 "target": "", "reference": "jump_point, median", "reference_value": round(rp["jps_first"], 1),
                 "ratio": round(rp["dsl_first"] / rp["jps_first"], 3)})
    if rp["wrong"]:
        for row in rows[-5:]:
            row["failed"] = f"{rp['wrong']} re-plans whose length differs from the fresh search's"
    return rows
