"""Grid planners (S6) against the Moving AI benchmark's optimal lengths, and their rules and errors."""
import math
import subprocess
import sys

import numpy as np
import pytest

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
PLANNERS = [AStar, JumpPoint, jump_point_landmarks, IncrementalSearch]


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
