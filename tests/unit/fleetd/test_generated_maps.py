"""The generated rooms and mazes (`fleetd.datasets.generated_maps`): their layouts, their oracle
(SciPy's Dijkstra, checked against the Moving AI benchmark's optimal lengths), and every grid
planner optimal on them."""
import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components, dijkstra

from fleetd.config.station import PlanningConfig
from fleetd.datasets.generated_maps import maze, octile_graph, rooms, scenario
from fleetd.datasets.movingai import load
from fleetd.planning.dstar_lite import IncrementalSearch
from fleetd.planning.grid_search import AStar, JumpPoint, PlanningGrid


def _free_components(blocked):
    graph = octile_graph(blocked)
    _, labels = connected_components(graph, directed=False)
    return np.unique(labels[blocked.ravel() == 0]).size


def test_rooms_have_one_door_in_every_wall_and_are_connected():
    blocked = rooms(128, 4, seed=3)
    room = 32
    for k in (1, 2, 3):
        for line in (blocked[k * room, :], blocked[:, k * room]):
            for j in range(4):
                segment = line[j * room + 1:(j + 1) * room]
                gaps = np.flatnonzero(np.diff(np.r_[1, segment, 1].astype(int)) == -1)     # openings' first cells
                assert gaps.size == 1, (k, j, segment)
                assert 1 <= (segment == 0).sum() <= room // 8
    assert _free_components(blocked) == 1
    assert np.array_equal(blocked, rooms(128, 4, seed=3))
    assert not np.array_equal(blocked, rooms(128, 4, seed=4))


def test_a_maze_is_perfect_corridors_of_its_width_all_connected():
    corridor, size = 3, 101
    blocked = maze(size, corridor, seed=2)
    n = (size - 1) // (corridor + 1)
    assert _free_components(blocked) == 1
    # a perfect maze: its corridor cells and their openings form a tree (n² cells, n² - 1 openings)
    pitch = corridor + 1
    openings = 0
    for r in range(n):
        for c in range(n):
            top, left = 1 + r * pitch, 1 + c * pitch
            assert not blocked[top:top + corridor, left:left + corridor].any()
            if c + 1 < n:
                openings += not blocked[top:top + corridor, left + corridor].any()
            if r + 1 < n:
                openings += not blocked[top + corridor, left:left + corridor].any()
    assert openings == n * n - 1
    with pytest.raises(ValueError, match="corridor"):
        maze(8, 0)


def test_the_oracle_gives_the_moving_ai_optimal_lengths(shared_data):
    blocked, problems = load(shared_data / "movingai/den312d.map", shared_data / "movingai/den312d.map.scen")
    w = blocked.shape[1]
    problems = problems[::2]
    starts = sorted({p.start for p in problems})
    dist = dijkstra(octile_graph(blocked), directed=False, indices=[r * w + c for r, c in starts])
    row = {s: i for i, s in enumerate(starts)}
    wrong = [(p, dist[row[p.start], p.goal[0] * w + p.goal[1]]) for p in problems
             if abs(dist[row[p.start], p.goal[0] * w + p.goal[1]] - p.optimal) > 1e-4]
    assert len(problems) > 100 and not wrong, wrong[:3]


def test_a_scenario_spreads_its_goals_from_near_to_far():
    blocked = rooms(96, 3, seed=1)
    problems = scenario(blocked, starts=4, per_start=6, seed=5)
    assert len(problems) == 24
    for k in range(4):
        lengths = [p.optimal for p in problems[6 * k:6 * k + 6]]
        assert lengths == sorted(lengths) and lengths[0] >= 1.0 and lengths[-1] > 40
        assert [p.bucket for p in problems[6 * k:6 * k + 6]] == list(range(6))
    assert problems == scenario(blocked, starts=4, per_start=6, seed=5)


PLANNERS = {"astar": AStar, "jump_point": JumpPoint, "jump_point_cells": lambda: JumpPoint(blocks=False),
            "jump_point_landmarks": lambda: JumpPoint(landmarks=16),
            "jump_point_table_landmarks": lambda: JumpPoint(landmarks=16, table=True),
            "jump_point_as_the_station": lambda: JumpPoint(landmarks=PlanningConfig().landmarks, table=True),
            "dstar_lite": IncrementalSearch}


@pytest.mark.parametrize("planner", PLANNERS.values(), ids=PLANNERS.keys())
@pytest.mark.parametrize("layout", ["rooms", "maze"])
def test_every_planner_is_optimal_on_rooms_and_mazes(planner, layout):
    blocked = rooms(160, 5, seed=7) if layout == "rooms" else maze(160, 4, seed=7)
    grid = PlanningGrid.from_blocked(blocked)
    search = planner()
    wrong = []
    for p in scenario(blocked, starts=6, per_start=8, seed=11):
        path = search.search(grid, p.start, p.goal)
        if abs(path.length - p.optimal) > 1e-4:
            wrong.append((p.start, p.goal, path.length, p.optimal))
    assert not wrong, wrong[:3]
