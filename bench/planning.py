"""Grid planners on the Moving AI maps (S6): query time and node expansions, 200 problems per map.

Ours: ``jump_point`` (the constrained A*, scanning cell by cell or 64 cells a word, or reading
the JPS+ jump table; guided by a 16-landmark differential heuristic, by the station's
default count on the table, and by the octile distance only) and ``astar`` (octile), all on compiled
kernels, same movement rules as the benchmark (8-connected, diagonal sqrt(2), no corner
cutting), run problem by problem in turn over 3 passes, every length checked against the
benchmark's optimum (a wrong one fails the map's rows).  The landmark and jump tables are
built once per map and timed apart.

The Moving AI maps are a game map (den312d), city streets (Boston_0_256) and a random map
(random512-40-5); the rooms (``rooms512-64``: 64 rooms of 64²) and the maze (``maze512-4``: 4-cell
corridors) are generated like the benchmark's, from a seed, with SciPy's Dijkstra as their
oracle (`fleetd.datasets.generated_maps`).
References in the same run, when installed (``.[bench]``): python-tcod's C A* (`bench.tcod_reference`:
the same movement rules, interleaved with ours and its answers checked), and ``pyastar2d`` (C++
A*), which lets diagonal steps cut corners, so its paths can be shorter than the benchmark's
optimum and its search is not the same problem — its times are a speed reference only.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from bench.precondition import PreconditionFailed
from fleetd.config.station import PlanningConfig
from fleetd.planning.grid_search import AStar, JumpPoint, PlanningGrid
from fleetd.datasets.generated_maps import maze, rooms, scenario
from fleetd.datasets.movingai import load

DATA = Path(__file__).resolve().parents[1].parent / "shared/data/movingai"
MAPS = ("den312d", "Boston_0_256", "random512-40-5")
GENERATED = {"rooms512-64": lambda: rooms(512, 8, seed=0), "maze512-4": lambda: maze(512, 4, seed=0)}
LANDMARKS = 16
STATION_LANDMARKS = PlanningConfig().landmarks    # what the station's jump_point is guided by
REPLAN_TRIALS = 20
PASSES = 3


def _time(fn, problems) -> tuple[np.ndarray, np.ndarray]:
    times, exps = [], []
    for p in problems:
        t0 = time.perf_counter()
        e = fn(p)
        times.append(time.perf_counter() - t0)
        exps.append(e)
    return np.array(times) * 1000.0, np.array(exps)


def _interleaved(methods: dict, grid, problems, passes: int | None = None):
    """Every method on every problem, problem by problem, in an order that turns each problem
    (so that no method always runs first on a warm cache), over ``passes`` passes: each
    method's times (ms, every pass) and expansions, and the answers off the optimum."""
    passes = PASSES if passes is None else passes
    names = list(methods)
    times = {n: [] for n in names}
    exps = {n: [] for n in names}
    wrong = []
    for k in range(passes):
        for i, p in enumerate(problems):
            for j in range(len(names)):
                n = names[(i + j + k) % len(names)]
                t0 = time.perf_counter()
                path = methods[n].search(grid, p.start, p.goal)
                times[n].append(time.perf_counter() - t0)
                if k == 0:
                    exps[n].append(path.expansions)
                    if abs(path.length - p.optimal) > 1e-4:
                        wrong.append((n, p.start, p.goal, path.length, p.optimal))
    return ({n: np.array(v) * 1000.0 for n, v in times.items()}, {n: np.array(v) for n, v in exps.items()}, wrong)


def _call_overhead(n: int = 20000) -> dict:
    """What a query costs beyond its search: `JumpPoint.search` on the JPS+ table with the start
    its goal (no expansion but the start), against the compiled call alone with the same
    arguments, median of 5 runs of ``n`` calls each (µs a call)."""
    from fleetd.planning.grid_kernels import jps_route

    grid = PlanningGrid.from_blocked(np.zeros((64, 64), np.uint8))
    table, padded, buf, lm = grid.jump_table(), grid.padded, grid.buffers, grid.landmarks(0)
    search, cell = JumpPoint(table=True), (32, 32)
    search.search(grid, cell, cell)
    full, kernel = [], []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            search.search(grid, cell, cell)
        full.append((time.perf_counter() - t0) / n * 1e6)
        t0 = time.perf_counter()
        for _ in range(n):
            jps_route(padded, 32, 32, 32, 32, 0, buf, lm, table, None)
        kernel.append((time.perf_counter() - t0) / n * 1e6)
    f, k = float(np.median(full)), float(np.median(kernel))
    return {"key": "call_overhead", "figure": "one JumpPoint.search (JPS+ table) whose start is its goal: the cost of a "
                                              "query beyond its search",
            "value": round(f, 2), "unit": "us", "target": "a few us (issue 19)",
            "reference": "the compiled call alone (jps_route), same arguments", "reference_value": round(k, 2),
            "ratio": round(f / k, 2)}


def replan_1000(rng: np.random.Generator, trials: int = 20) -> dict[str, float]:
    """Re-plans on a 1000x1000 grid (10 % random blocks), the robot a quarter of the way along:
    after a 30-cell obstacle lands on the route, and after one lands off it.  Median and p95 ms
    (``<key>_p95``) of ``jump_point`` searching afresh (octile only, and guided by the landmark
    table of the map as it was before the obstacle) and of ``dstar_lite`` repairing its search
    (the grid's buffers and the diff of the cells are inside the timings), of ``jump_point`` on
    the map's JPS+ table with the obstacle's patch (made inside the timing), and of each first
    plan; ``wrong``: re-plans whose length differs from the fresh octile search's (all optimal)."""
    from fleetd.planning.dstar_lite import IncrementalSearch
    from fleetd.planning.grid_search import NoPath

    t: dict[str, list[float]] = {k: [] for k in ("jps_first", "jps_on", "jps_off", "dsl_first", "dsl_on", "dsl_off",
                                                 "jpl_on", "jpl_off", "jpt_on", "jpt_off")}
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
        base.landmarks(STATION_LANDMARKS)     # the map's tables, built when the map is (outside the timings)
        base.jump_table()
        guided = JumpPoint(landmarks=STATION_LANDMARKS)
        tabled = JumpPoint(landmarks=STATION_LANDMARKS, table=True)
        t_off = timed("jpt_off", lambda: tabled.search(base.blocking(off ^ blocked), here, goal, heuristic_grid=base))
        t_on = timed("jpt_on", lambda: tabled.search(base.blocking((on | off) ^ blocked), here, goal,
                                                     heuristic_grid=base))
        g_off = timed("jpl_off", lambda: guided.search(PlanningGrid.from_blocked(off), here, goal, heuristic_grid=base))
        g_on = timed("jpl_on", lambda: guided.search(PlanningGrid.from_blocked(on | off), here, goal,
                                                      heuristic_grid=base))
        f_off = timed("jps_off", lambda: JumpPoint().search(PlanningGrid.from_blocked(off), here, goal))
        d_off = timed("dsl_off", lambda: inc.search(PlanningGrid.from_blocked(off), here, goal))
        a = timed("jps_on", lambda: JumpPoint().search(PlanningGrid.from_blocked(on | off), here, goal))
        b = timed("dsl_on", lambda: inc.search(PlanningGrid.from_blocked(on | off), here, goal))
        for fresh, others in ((f_off, (g_off, d_off, t_off)), (a, (g_on, b, t_on))):
            for other in others:
                if (fresh is None) != (other is None) or (fresh is not None and abs(fresh.length - other.length) > 1e-6):
                    wrong += 1
        found += a is not None
    out = {k: 1000 * float(np.median(v)) for k, v in t.items()}
    out.update({f"{k}_p95": 1000 * float(np.percentile(v, 95)) for k, v in t.items()})
    out["found"] = found / trials
    out["wrong"] = wrong
    return out


def _maps(per_map: int):
    """(name, blocked mask, problems) of every map: the Moving AI ones (``per_map`` of each
    scenario's problems, spread over its buckets), then the generated ones."""
    for name in MAPS:
        blocked, problems = load(DATA / f"{name}.map", DATA / f"{name}.map.scen")
        idx = np.linspace(0, len(problems) - 1, min(per_map, len(problems))).round().astype(int)
        yield name, blocked, [problems[i] for i in idx]
    for name, make in GENERATED.items():
        blocked = make()
        yield name, blocked, scenario(blocked, starts=max(1, per_map // 10), per_start=10, seed=1)


def run(per_map: int = 200) -> list[dict]:
    if not DATA.is_dir():
        raise PreconditionFailed(f"the Moving AI maps are not there: {DATA} (../shared/data, data/README.md)")
    try:
        import pyastar2d
    except ImportError:
        pyastar2d = None
    try:
        from bench.tcod_reference import TcodAStar
    except ImportError:
        TcodAStar = None
    rows = []
    for name, blocked, problems in _maps(per_map):
        grid = PlanningGrid.from_blocked(blocked)
        PlanningGrid.from_blocked(np.zeros((4, 4), np.uint8)).landmarks(1)   # compile outside the timings
        PlanningGrid.from_blocked(np.zeros((4, 4), np.uint8)).jump_table()
        t0 = time.perf_counter()
        lm_bytes = grid.landmarks(LANDMARKS).nbytes
        table_ms = (time.perf_counter() - t0) * 1000.0
        t0 = time.perf_counter()
        station_bytes = grid.landmarks(STATION_LANDMARKS).nbytes
        station_table_ms = (time.perf_counter() - t0) * 1000.0
        t0 = time.perf_counter()
        grid.jump_table()
        jump_table_ms = (time.perf_counter() - t0) * 1000.0
        t0 = time.perf_counter()
        grid.bitboards
        bits_ms = (time.perf_counter() - t0) * 1000.0
        methods = {"table": JumpPoint(landmarks=LANDMARKS, table=True), "blocks": JumpPoint(landmarks=LANDMARKS),
                   "jps": JumpPoint(landmarks=LANDMARKS, blocks=False), "plain_table": JumpPoint(table=True),
                   "plain_blocks": JumpPoint(), "plain": JumpPoint(blocks=False), "astar": AStar(),
                   "station": JumpPoint(landmarks=STATION_LANDMARKS, table=True)}
        if TcodAStar is not None:
            methods["tcod"] = TcodAStar(blocked)
        times, exps, all_wrong = _interleaved(methods, grid, problems)
        wrong = [w for w in all_wrong if w[0] != "tcod"]
        jt, je, at, ae = times["jps"], exps["jps"], times["astar"], exps["astar"]
        tt, te, pt0, pe0 = times["table"], exps["table"], times["plain"], exps["plain"]
        ptt, bt, pbt = times["plain_table"], times["blocks"], times["plain_blocks"]
        map_rows = [
            {"key": f"{name}/jump_point_blocks_time",
             "figure": f"{name}: jump_point scanning 64 cells a word ({LANDMARKS} landmarks), query time median / p95 "
                       f"(the bits: {bits_ms:.1f} ms once per map)",
             "value": f"{np.median(bt):.4f} / {np.percentile(bt, 95):.4f}", "unit": "ms", "target": "",
             "reference": "jump_point scanning cell by cell, median", "reference_value": round(float(np.median(jt)), 4),
             "ratio": round(float(np.median(bt) / np.median(jt)), 3)},
            {"key": f"{name}/jump_point_blocks_octile",
             "figure": f"{name}: jump_point scanning 64 cells a word, octile only, query time median / expansions",
             "value": f"{np.median(pbt):.4f} ms / {np.median(exps['plain_blocks']):.0f}", "unit": "", "target": "",
             "reference": "jump_point scanning cell by cell, octile only, median",
             "reference_value": round(float(np.median(pt0)), 4), "ratio": round(float(np.median(pbt) / np.median(pt0)), 3)},
            {"key": f"{name}/jump_point_table_time",
             "figure": f"{name}: jump_point on the JPS+ table with {LANDMARKS} landmarks, query time median / p95 "
                       f"(interleaved, {PASSES} passes)",
             "value": f"{np.median(tt):.4f} / {np.percentile(tt, 95):.4f}", "unit": "ms", "target": "",
             "reference": "our astar, median", "reference_value": round(float(np.median(at)), 4),
             "ratio": round(float(np.median(tt) / np.median(at)), 4)},
            {"key": f"{name}/jump_point_table_station",
             "figure": f"{name}: jump_point as the station runs it, on the JPS+ table with {STATION_LANDMARKS} "
                       f"landmarks ({station_bytes / 1e6:.1f} MB, {station_bytes / blocked.size:.0f} bytes a cell, "
                       f"built in {station_table_ms:.0f} ms), query time median / p95 / expansions",
             "value": f"{np.median(times['station']):.4f} / {np.percentile(times['station'], 95):.4f} ms / "
                      f"{np.median(exps['station']):.0f}", "unit": "", "target": "",
             "reference": f"the JPS+ table with {LANDMARKS} landmarks, median", "reference_value": round(float(np.median(tt)), 4),
             "ratio": round(float(np.median(times["station"]) / np.median(tt)), 3)},
            {"key": f"{name}/jump_point_table_octile",
             "figure": f"{name}: jump_point on the JPS+ table, octile only, query time median / expansions",
             "value": f"{np.median(ptt):.4f} ms / {np.median(exps['plain_table']):.0f}", "unit": "", "target": "",
             "reference": "jump_point scanning cell by cell, octile only, median time", "reference_value": round(float(np.median(pt0)), 4),
             "ratio": round(float(np.median(ptt) / np.median(pt0)), 3)},
            {"key": f"{name}/jump_point_time", "figure": f"{name}: jump_point scanning cell by cell ({LANDMARKS} landmarks) query time, median / p95",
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
            {"key": f"{name}/landmark_table", "figure": f"{name}: the {LANDMARKS}-landmark table, once per map "
                                                       f"({lm_bytes / 1e6:.1f} MB, {lm_bytes / blocked.size:.0f} bytes a cell)",
             "value": round(table_ms, 1),
             "unit": "ms", "target": "", "reference": "one jump_point query, median",
             "reference_value": round(float(np.median(jt)), 3), "ratio": round(table_ms / float(np.median(jt)), 1)},
            {"key": f"{name}/jump_table", "figure": f"{name}: the JPS+ jump table, once per map "
                                                   f"({grid.jump_table().nbytes / 1e6:.1f} MB)",
             "value": round(jump_table_ms, 1), "unit": "ms", "target": "",
             "reference": "the landmark table", "reference_value": round(table_ms, 1),
             "ratio": round(jump_table_ms / table_ms, 3)},
        ]
        if wrong:
            for row in map_rows:
                row["failed"] = f"{len(wrong)} answers differ from the benchmark's optimum, e.g. {wrong[0]}"
        rows += map_rows
        if TcodAStar is not None:
            ct = times["tcod"]
            st = times["station"]
            row = {"key": f"{name}/tcod", "figure": f"{name}: jump_point as the station runs it (JPS+ table, "
                                                  f"{STATION_LANDMARKS} landmarks), median query time, against "
                                                  f"python-tcod's C A* (no corner cutting, interleaved; its p95 "
                                                  f"{np.percentile(ct, 95):.3f} ms)",
                   "value": round(float(np.median(st)), 4), "unit": "ms", "target": "",
                   "reference": "tcod.path.Pathfinder (libtcod A*), median", "reference_value": round(float(np.median(ct)), 4),
                   "ratio": round(float(np.median(st) / np.median(ct)), 4)}
            tcod_wrong = [w for w in all_wrong if w[0] == "tcod"]
            if tcod_wrong:
                row["failed"] = f"{len(tcod_wrong)} of tcod's answers differ from the optimum, e.g. {tcod_wrong[0]}"
            rows.append(row)
        if pyastar2d is not None:
            weights = np.where(blocked > 0, np.inf, 1.0).astype(np.float32)
            pt, _ = _time(lambda p: (pyastar2d.astar_path(weights, p.start, p.goal, allow_diagonal=True), 0)[1],
                          problems)
            rows.append({"key": f"{name}/pyastar2d", "figure": f"{name}: jump_point median query time against pyastar2d (C++ A*, cuts corners)",
                         "value": round(float(np.median(jt)), 3), "unit": "ms", "target": "",
                         "reference": "pyastar2d.astar_path, median", "reference_value": round(float(np.median(pt)), 3),
                         "ratio": round(float(np.median(jt) / np.median(pt)), 3)})
    rows.append(_call_overhead())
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
                                f"jump_point guided by the map's {STATION_LANDMARKS} landmarks (the station's)"),
                               (f"replan_{where}/jump_point_table", "jpt",
                                f"jump_point on the map's JPS+ table patched for the obstacle, {STATION_LANDMARKS} "
                                f"landmarks (the station's)")):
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
        for row in rows[-7:]:
            row["failed"] = f"{rp['wrong']} re-plans whose length differs from the fresh search's"
    return rows
