"""D* Lite (incremental re-planning): after cells change and the start moves, the repaired search
gives the same optimal lengths as a fresh A* (whose lengths the Moving AI tests check), and a
change that does not touch the route costs next to nothing."""
import numpy as np
import pytest

from fleetd.planning.dstar_lite import DStarLite, IncrementalSearch
from fleetd.planning.grid_search import AStar, NoPath, PlanningGrid


def _astar_length(blocked, start, goal):
    try:
        return AStar().search(PlanningGrid.from_blocked(blocked), start, goal).length
    except NoPath:
        return None


def _valid(blocked, cells):
    for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:]):
        dr, dc = r1 - r0, c1 - c0
        assert max(abs(dr), abs(dc)) == 1 and not blocked[r1, c1]
        if dr and dc:
            assert not blocked[r0 + dr, c0] and not blocked[r0, c0 + dc], "corner cut"


@pytest.mark.parametrize("seed", range(6))
def test_repairs_match_a_fresh_search_as_cells_change_and_the_robot_moves(seed):
    rng = np.random.default_rng(seed)
    n, goal = 32, (31, 31)
    for _trial in range(8):
        blocked = (rng.random((n, n)) < 0.25).astype(np.uint8)
        blocked[:2, :2] = 0
        blocked[-2:, -2:] = 0
        d = DStarLite(blocked, goal)
        start = (0, 0)
        for _step in range(6):
            cells = d.plan(start)
            want = _astar_length(blocked, start, goal)
            if want is None:
                assert cells is None
                break
            assert cells is not None and cells[0] == start and cells[-1] == goal
            _valid(blocked, cells)
            assert d.cost_to_goal(start) == pytest.approx(want, abs=1e-6)
            start = cells[min(len(cells) - 1, 5)]
            r, c = cells[min(len(cells) - 1, 10)]
            blocked = blocked.copy()
            if rng.random() < 0.6:
                blocked[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2] = 1      # an obstacle lands on the route
            else:
                blocked[rng.integers(0, n, 25), rng.integers(0, n, 25)] = 0   # cells found free
            blocked[start] = 0
            blocked[goal] = 0
            d.move_to(start)
            d.update(blocked)


def test_a_change_off_the_route_is_repaired_with_almost_no_work():
    rng = np.random.default_rng(3)
    blocked = (rng.random((200, 200)) < 0.1).astype(np.uint8)
    blocked[:3, :3] = 0
    blocked[-3:, -3:] = 0
    search = IncrementalSearch()
    first = search.search(PlanningGrid.from_blocked(blocked), (1, 1), (198, 198))
    assert not search.last_repaired
    far = blocked.copy()
    far[0:6, 190:196] = 1              # a corner far from the diagonal route
    again = search.search(PlanningGrid.from_blocked(far), (1, 1), (198, 198))
    assert search.last_repaired and again.length == pytest.approx(first.length)
    assert again.expansions < first.expansions / 50
    on_route = far.copy()
    r, c = first.cells[len(first.cells) // 2]
    on_route[r - 4:r + 5, c - 4:c + 5] = 1
    moved = first.cells[len(first.cells) // 4]
    third = search.search(PlanningGrid.from_blocked(on_route), moved, (198, 198))
    assert third.length == pytest.approx(_astar_length(on_route, moved, (198, 198)), abs=1e-6)
    assert third.expansions < first.expansions


def test_keeps_the_searches_of_the_last_few_goals():
    grid = PlanningGrid.from_blocked(np.zeros((20, 20), np.uint8))
    search = IncrementalSearch(keep=2)
    for goal in [(19, 19), (0, 19), (19, 0)]:
        search.search(grid, (0, 0), goal)
    search.search(grid, (1, 1), (19, 0))
    assert search.last_repaired
    search.search(grid, (1, 1), (19, 19))     # dropped: the oldest of three
    assert not search.last_repaired
