"""Grid planners (S6) against the Moving AI benchmark's optimal lengths, and their rules and errors."""
import math
import subprocess
import sys

import numpy as np
import pytest

from fleetd.config.station import PlanningConfig
from fleetd.mapping.occupancy import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from fleetd.planning.grid_search import (
    AStar,
    Cancelled,
    JumpPoint,
    NoPath,
    Occupied,
    OutsideMap,
    PlanningGrid,
)
from fleetd.planning.dstar_lite import IncrementalSearch
from fleetd.datasets.movingai import load
from fleetd.planning.movingai import parse_map, parse_scen



def jump_point_landmarks(**options):
    return JumpPoint(landmarks=16, **options)


jump_point_landmarks.name = "jump_point_landmarks"


def jump_point_table(**options):
    return JumpPoint(table=True, **options)


jump_point_table.name = "jump_point_table"


def jump_point_table_landmarks(**options):
    return JumpPoint(table=True, landmarks=16, **options)


jump_point_table_landmarks.name = "jump_point_table_landmarks"


def jump_point_as_the_station(**options):
    return JumpPoint(table=True, landmarks=PlanningConfig().landmarks, **options)


jump_point_as_the_station.name = "jump_point_as_the_station"
PLANNERS = [AStar, JumpPoint, jump_point_landmarks, jump_point_table, jump_point_table_landmarks,
            jump_point_as_the_station, IncrementalSearch]


def _benchmark(shared_data, name, every=1):
    blocked, problems = load(shared_data / f"movingai/{name}.map", shared_data / f"movingai/{name}.map.scen")
    return PlanningGrid.from_blocked(blocked), problems[::every]


@pytest.mark.parametrize("planner", PLANNERS, ids=lambda p: p.name)
@pytest.mark.parametrize("name,every", [("den312d", 1), ("Boston_0_256", 1), ("random512-40-5", 10)])
def test_optimal_lengths_of_the_moving_ai_benchmark(shared_data, planner, name, every):
    grid, problems = _benchmark(shared_data, name, every)
    assert len(problems) >= (500 if every > 1 else 290)
    p = planner()
    wrong = []
    for k, prob in enumerate(problems):
        path = p.search(grid, prob.start, prob.goal)
        if abs(path.length - prob.optimal) > 1e-4:
            wrong.append((k, path.length, prob.optimal))
    assert not wrong, wrong[:5]


def _check_path(grid, path, start, goal):
    cells = path.cells
    assert cells[0] == start and cells[-1] == goal
    length = 0.0
    for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:]):
        dr, dc = r1 - r0, c1 - c0
        assert max(abs(dr), abs(dc)) == 1 and not grid.blocked[r1, c1]
        if dr and dc:
            assert not grid.blocked[r0 + dr, c0] and not grid.blocked[r0, c0 + dc], "corner cut"
        length += math.sqrt(2) if dr and dc else 1.0
    assert length == pytest.approx(path.length)


def test_jump_point_expands_far_fewer_nodes_and_gives_a_valid_path(shared_data):
    grid, problems = _benchmark(shared_data, "Boston_0_256", 10)
    a_exp, j_exp = [], []
    for prob in problems:
        a, j = AStar().search(grid, prob.start, prob.goal), JumpPoint().search(grid, prob.start, prob.goal)
        _check_path(grid, a, prob.start, prob.goal)
        _check_path(grid, j, prob.start, prob.goal)
        a_exp.append(a.expansions)
        j_exp.append(j.expansions)
    assert np.median(a_exp) >= 10 * np.median(j_exp)


def test_landmarks_cut_expansions_tenfold_on_the_random_map(shared_data):
    """On random512-40-5 JPS alone expands only ~2.5x fewer nodes than A*; the differential
    heuristic of 16 landmarks takes it past 10x (counts, not times)."""
    grid, problems = _benchmark(shared_data, "random512-40-5", 40)
    a_exp = [AStar().search(grid, p.start, p.goal).expansions for p in problems]
    l_exp = [jump_point_landmarks().search(grid, p.start, p.goal).expansions for p in problems]
    assert np.median(a_exp) >= 10 * np.median(l_exp)


def test_a_map_s_landmarks_stay_exact_when_obstacles_are_added():
    rng = np.random.default_rng(8)
    base = (rng.random((60, 60)) < 0.2).astype(np.uint8)
    base[:2, :2] = 0
    base[-2:, -2:] = 0
    base_grid = PlanningGrid.from_blocked(base)
    jps = jump_point_landmarks()
    for _ in range(10):
        more = base | (rng.random((60, 60)) < 0.08).astype(np.uint8)
        more[:2, :2] = 0
        more[-2:, -2:] = 0
        grid = PlanningGrid.from_blocked(more)
        try:
            want = AStar().search(grid, (0, 0), (59, 59)).length
        except NoPath:
            continue
        assert jps.search(grid, (0, 0), (59, 59), heuristic_grid=base_grid).length == pytest.approx(want, abs=1e-9)
    fewer = base.copy()
    fewer[base == 1] = 0
    with pytest.raises(ValueError, match="subset"):
        jps.search(PlanningGrid.from_blocked(fewer), (0, 0), (59, 59), heuristic_grid=base_grid)


@pytest.mark.parametrize("planner", PLANNERS, ids=lambda p: p.name)
def test_typed_errors(planner):
    blocked = np.zeros((10, 10), np.uint8)
    blocked[:, 5] = 1                                   # a wall: the two halves do not connect
    grid = PlanningGrid.from_blocked(blocked)
    with pytest.raises(OutsideMap, match="goal"):
        planner().search(grid, (0, 0), (10, 3))
    with pytest.raises(Occupied, match="start"):
        planner().search(grid, (3, 5), (0, 0))
    with pytest.raises(NoPath):
        planner().search(grid, (0, 0), (9, 9))
    blocked[9, 5] = 0
    with pytest.raises(Cancelled):
        planner(max_expansions=3).search(PlanningGrid.from_blocked(blocked), (0, 0), (0, 9))
    assert planner().search(PlanningGrid.from_blocked(blocked), (0, 0), (0, 9)).length > 9


def test_no_corner_cutting_between_two_diagonal_blocks():
    blocked = np.zeros((3, 3), np.uint8)
    blocked[0, 1] = blocked[1, 0] = 1                 # (0,0) touches (1,1) only at a corner
    grid = PlanningGrid.from_blocked(blocked)
    for planner in PLANNERS:
        with pytest.raises(NoPath):
            planner().search(grid, (0, 0), (2, 2))


def test_unknown_cells_blocked_or_costly():
    cells = np.full((5, 12), FREE, np.int8)
    cells[1:4, 3:9] = UNKNOWN
    cells[0, 3:9] = OCCUPIED                            # the way round is along row 4
    occ = OccupancyGrid(0.5, 0.0, 0.0, cells)
    blocked = PlanningGrid.from_occupancy(occ, unknown="blocked")
    path = AStar().search(blocked, (2, 0), (2, 11))
    assert all(cells[r, c] != UNKNOWN for r, c in path.cells)
    costly = PlanningGrid.from_occupancy(occ, unknown="cost", unknown_cost=1.05)
    through = JumpPoint().search(costly, (2, 0), (2, 11))
    assert through.planner == "astar"                   # JPS is exact only on uniform cost: A* answers
    assert through.length == pytest.approx(5 + 6 * 1.05)  # straight across 6 unknown cells beats the detour
    assert through.length < path.length
    with pytest.raises(ValueError, match="unknown_cost"):
        PlanningGrid.from_occupancy(occ, unknown_cost=0.5)
    assert blocked.centre_of(blocked.cell_of(3.2, 1.1)) == (3.25, 1.25)


def test_formats_name_the_bad_line():
    with pytest.raises(ValueError, match="height"):
        parse_map("type octile\nmap\n...\n")
    assert parse_map("type octile\nheight 2\nwidth 3\nmap\n.@.\nGTS\n").tolist() == [[0, 1, 0], [0, 1, 0]]
    with pytest.raises(ValueError, match=r"scen:3: expected 9 fields"):
        parse_scen("version 1\n0\tm.map\t3\t2\t0\t0\t2\t1\t2.41421356\n0\tm.map\t3\n")


def test_the_movingai_command(shared_data, tmp_path):
    m, s = shared_data / "movingai/den312d.map", shared_data / "movingai/den312d.map.scen"
    out = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "plan", "movingai", str(m), str(s), "--limit", "30"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert lines[-1] == "30 passed, 0 failed" and "median" in lines[-2] and "expansions" in lines[-2]
    out = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "plan", "movingai", str(m), str(s), "--limit", "30",
                          "--table"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "jump table in" in out.stdout and out.stdout.strip().splitlines()[-1] == "30 passed, 0 failed"
    out = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "plan", "movingai", str(m), str(s), "--table",
                          "--planner", "astar"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "--table is for --planner jump_point" in out.stderr
    bad = tmp_path / "bad.scen"
    rows = s.read_text().splitlines()[:4]
    rows[2] = "\t".join(rows[2].split("\t")[:8] + ["99.0"])   # a wrong optimal length
    bad.write_text("\n".join(rows) + "\n")
    out = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "plan", "movingai", str(m), str(bad),
                          "--planner", "astar"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 1
    assert "optimal 99.000000" in out.stdout and out.stdout.strip().splitlines()[-1] == "2 passed, 1 failed"


def test_an_overlay_grid_shares_the_search_buffers_and_keeps_the_costs():
    base = PlanningGrid.from_blocked(np.zeros((20, 20), np.uint8))
    extra = np.zeros((20, 20), np.uint8)
    extra[5:15, 10] = 1
    assert base.uniform
    over = base.blocking(extra)
    assert over.buffers is base.buffers and over.cost is base.cost and over.uniform
    assert over.blocked[7, 10] == 1 and base.blocked[7, 10] == 0
    a = JumpPoint().search(over, (10, 0), (10, 19))
    b = AStar().search(PlanningGrid.from_blocked(base.blocked | extra), (10, 0), (10, 19))
    assert a.length == pytest.approx(b.length) and JumpPoint().search(base, (10, 0), (10, 19)).length == 19


# -- JPS+ (fleetd.planning.jump_table) -------------------------------------------------------
def _scanned_table(blocked):
    """Every cell's and direction's entry by walking the grid in plain Python: the jump point
    (`grid_kernels._jump` run as Python, with no goal) at +steps, else -(free steps to the wall)."""
    from fleetd.planning.grid_kernels import _jump, pad
    from fleetd.planning.jump_table import DC, DR

    padded = pad(blocked)
    h, w = blocked.shape
    out = np.zeros((8, h, w), np.int64)
    for k in range(8):
        dr, dc = int(DR[k]), int(DC[k])
        for r in range(h):
            for c in range(w):
                if blocked[r, c]:
                    continue
                jr, jc = _jump.py_func(padded, r, c, dr, dc, -9, -9, None)
                if jr >= 0:
                    out[k, r, c] = max(abs(jr - r), abs(jc - c))
                    continue
                n, rr, cc = 0, r, c
                while 0 <= rr + dr < h and 0 <= cc + dc < w and not blocked[rr + dr, cc + dc] and \
                        not (dr and dc and (blocked[rr + dr, cc] or blocked[rr, cc + dc])):
                    n, rr, cc = n + 1, rr + dr, cc + dc
                out[k, r, c] = -n
    return out


def test_the_jump_table_is_what_scanning_every_cell_finds():
    from fleetd.planning.grid_kernels import pad
    from fleetd.planning.jump_table import jump_table

    rng = np.random.default_rng(3)
    for _ in range(25):
        h, w = rng.integers(2, 24, 2)
        blocked = (rng.random((h, w)) < rng.uniform(0.0, 0.45)).astype(np.uint8)
        assert np.array_equal(np.moveaxis(jump_table(pad(blocked)), 2, 0), _scanned_table(blocked))


def test_a_repaired_jump_table_equals_one_built_afresh():
    """The overlay's repair, cell for cell, against a table built on the grid with the cells added:
    scattered cells, a block on a corridor's mouth, a wall across the map, cells at the border."""
    from fleetd.planning.grid_kernels import pad
    from fleetd.planning.jump_table import jump_table, repair_jump_table

    rng = np.random.default_rng(4)
    for trial in range(40):
        h, w = rng.integers(3, 40, 2)
        blocked = (rng.random((h, w)) < rng.uniform(0.0, 0.35)).astype(np.uint8)
        extra = np.zeros((h, w), bool)
        kind = trial % 4
        if kind == 0:
            extra = rng.random((h, w)) < 0.05
        elif kind == 1:
            r, c = rng.integers(0, h), rng.integers(0, w)
            extra[r:r + 6, c:c + 6] = True
        elif kind == 2:
            r = rng.integers(0, h)
            extra[r, :] = True
            extra[r, rng.integers(0, w)] = False       # with one gap
        else:
            extra[0, :] = extra[:, -1] = True
        new = blocked | extra
        table = jump_table(pad(blocked))
        repair_jump_table(table, pad(new), np.flatnonzero(extra & (blocked == 0)))
        assert np.array_equal(table, jump_table(pad(new))), trial


def test_jps_plus_gives_a_star_s_lengths_and_valid_paths_on_random_grids():
    rng = np.random.default_rng(5)
    for _ in range(60):
        h, w = rng.integers(2, 50, 2)
        blocked = (rng.random((h, w)) < rng.uniform(0.0, 0.4)).astype(np.uint8)
        free = np.argwhere(blocked == 0)
        if len(free) < 2:
            continue
        grid = PlanningGrid.from_blocked(blocked)
        for _ in range(10):
            s, g = (tuple(int(v) for v in free[i]) for i in rng.integers(0, len(free), 2))
            try:
                want = AStar().search(grid, s, g)
            except NoPath:
                with pytest.raises(NoPath):
                    jump_point_table().search(grid, s, g)
                continue
            got = jump_point_table().search(grid, s, g)
            assert got.length == pytest.approx(want.length, abs=1e-9)
            _check_path(grid, got, s, g)


def test_an_overlay_s_jump_table_is_the_map_s_repaired_and_searches_stay_optimal():
    rng = np.random.default_rng(6)
    blocked = (rng.random((80, 80)) < 0.15).astype(np.uint8)
    blocked[:2, :2] = blocked[-2:, -2:] = 0
    base = PlanningGrid.from_blocked(blocked)
    base.jump_table()
    planner = jump_point_table_landmarks()
    for _ in range(8):
        extra = np.zeros(blocked.shape, np.uint8)
        r, c = rng.integers(5, 70, 2)
        extra[r:r + 8, c:c + 8] = 1
        over = base.blocking(extra)
        assert over.comes_from(base) and not over.has_jump_table
        try:
            want = AStar().search(PlanningGrid.from_blocked(blocked | extra), (0, 0), (79, 79)).length
        except NoPath:
            continue
        got = planner.search(over, (0, 0), (79, 79), heuristic_grid=base)
        assert got.length == pytest.approx(want, abs=1e-9)
        assert np.array_equal(over.jump_table(), PlanningGrid.from_blocked(blocked | extra).jump_table())


@pytest.mark.parametrize("landmarks", [0, 16])
def test_jps_plus_and_block_scans_find_the_very_path_cell_by_cell_jps_finds(shared_data, landmarks):
    """Same nodes in the same order: the same cells and expansions as the kernel scanning cell by
    cell, so the station's routes do not change with the table or the bits (every 5th problem of
    each map)."""
    for name in ("den312d", "Boston_0_256", "random512-40-5"):
        grid, problems = _benchmark(shared_data, name, 5 if name != "random512-40-5" else 25)
        cells = JumpPoint(landmarks=landmarks, blocks=False)
        others = JumpPoint(landmarks=landmarks, table=True), JumpPoint(landmarks=landmarks)
        for p in problems:
            a = cells.search(grid, p.start, p.goal)
            for other in others:
                b = other.search(grid, p.start, p.goal)
                assert np.array_equal(a.route, b.route) and a.expansions == b.expansions and a.length == b.length, \
                    (name, p.start, p.goal, other.table)


def test_a_block_scan_ends_where_the_cell_by_cell_scan_ends():
    """`bitboard.block_jump_straight` against `grid_kernels._jump_straight`, from every free cell in
    the four straight directions, on random grids up to 3 words wide, with a goal on the grid."""
    from numba import njit

    from fleetd.planning.bitboard import bitboards, block_jump_straight
    from fleetd.planning.grid_kernels import _jump_straight, pad

    @njit
    def mismatches(blocked, bits, gr, gc):
        bad = 0
        for r in range(blocked.shape[0] - 2):
            for c in range(blocked.shape[1] - 2):
                if blocked[r + 1, c + 1]:
                    continue
                for dr, dc in ((0, 1), (0, -1), (1, 0), (-1, 0)):
                    a = _jump_straight(blocked, r, c, dr, dc, gr, gc)
                    b = block_jump_straight(bits, r, c, dr, dc, gr, gc)
                    bad += a[0] != b[0] or a[1] != b[1]
        return bad

    rng = np.random.default_rng(8)
    checked = 0
    for _ in range(60):
        h, w = rng.integers(1, 200, 2)
        blocked = (rng.random((h, w)) < rng.choice([0.0, 0.05, 0.2, 0.45])).astype(np.uint8)
        free = np.argwhere(blocked == 0)
        if len(free) == 0:
            continue
        gr, gc = free[rng.integers(len(free))]
        padded = pad(blocked)
        assert mismatches(padded, bitboards(padded), gr, gc) == 0, (h, w)
        checked += 1
    assert checked > 50


def test_the_landmarks_dijkstra_gives_a_star_s_lengths():
    """Dial's buckets (`landmarks.dijkstra_kernel`): every cell's distance from a source is A*'s
    length to it, and inf where A* finds no path."""
    from fleetd.planning.landmarks import dijkstra_kernel

    rng = np.random.default_rng(9)
    for _ in range(15):
        h, w = rng.integers(2, 40, 2)
        blocked = (rng.random((h, w)) < rng.uniform(0.0, 0.4)).astype(np.uint8)
        free = np.argwhere(blocked == 0)
        if len(free) == 0:
            continue
        grid = PlanningGrid.from_blocked(blocked)
        src = tuple(int(v) for v in free[rng.integers(0, len(free))])
        dist = dijkstra_kernel(grid.padded, *src)
        for r, c in free[rng.integers(0, len(free), 20)]:
            d = dist[r * w + c]
            try:
                assert d == pytest.approx(AStar().search(grid, src, (int(r), int(c))).length, abs=1e-9)
            except NoPath:
                assert d == math.inf
        assert np.all(dist[blocked.ravel() == 1] == math.inf)


def test_the_landmarks_steps_are_their_distances_exactly():
    """The table (`landmarks.landmarks`) holds each cell's straight and diagonal steps from each
    landmark: a + b sqrt(2) is the Dijkstra's distance, and a cell the landmark cannot reach holds
    the type's largest value in both."""
    from fleetd.planning.landmarks import dijkstra_kernel, landmarks

    rng = np.random.default_rng(12)
    for _ in range(10):
        h, w = rng.integers(5, 60, 2)
        blocked = (rng.random((h, w)) < rng.uniform(0.1, 0.45)).astype(np.uint8)
        grid = PlanningGrid.from_blocked(blocked)
        table = landmarks(grid.padded, 6)
        assert table.dtype == np.uint16 and table.shape[0] == h * w and table.shape[2] == 2
        top = np.iinfo(table.dtype).max
        for i in range(table.shape[1]):
            a, b = table[:, i, 0].astype(float), table[:, i, 1].astype(float)
            source = int(np.flatnonzero((a == 0) & (b == 0))[0])
            dist = dijkstra_kernel(grid.padded, source // w, source % w)
            reached = np.isfinite(dist)
            assert np.allclose(a[reached] + b[reached] * math.sqrt(2.0), dist[reached], atol=1e-9)
            assert np.all(table[~reached, i, :] == top)


def test_landmarks_on_paths_of_more_than_65535_steps_and_across_components():
    """A serpentine of 1-cell corridors whose far ends are 80 000 steps apart takes 32-bit steps;
    the search with them gives A*'s lengths, and a goal in another component stays unreachable."""
    n = 400
    blocked = np.zeros((n, n), np.uint8)
    blocked[1::2, :] = 1                      # walls on every odd row, each open at one end, in turn
    blocked[1::4, -1] = 0
    blocked[3::4, 0] = 0
    island = blocked.copy()
    island[-1, :] = 1                          # the last row cut off from the rest
    island[-2, :] = 1
    island[-1, 3:9] = 0
    grid = PlanningGrid.from_blocked(island)
    table = grid.landmarks(4)
    assert table.dtype == np.uint32
    jps, astar = JumpPoint(landmarks=4), AStar()
    for start, goal in (((0, 0), (396, 5)), ((200, 17), (0, 399)), ((399, 3), (399, 8))):
        assert jps.search(grid, start, goal).length == pytest.approx(astar.search(grid, start, goal).length, abs=1e-6)
    with pytest.raises(NoPath):
        jps.search(grid, (0, 0), (399, 5))
