"""The auction (S10) against scipy's linear_sum_assignment and the OR-Library instance."""
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from fleetd.formation.auction import assign_slots, auction


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 13, 30, 64, 120, 200])
def test_same_total_as_scipy_on_random_squared_distances(n):
    rng = np.random.default_rng(n)
    for _ in range(3 if n > 60 else 10):
        p, s = rng.uniform(-20, 20, (n, 2)), rng.uniform(-20, 20, (n, 2))
        cost = ((p[:, None] - s[None]) ** 2).sum(axis=2)
        holds, total = assign_slots(p, s)
        assert sorted(holds.tolist()) == list(range(n))            # a permutation
        r, c = linear_sum_assignment(cost)
        want = cost[r, c].sum()
        assert total == pytest.approx(want, rel=1e-9, abs=1e-9 * cost.max())


@pytest.mark.parametrize("n", [2, 7, 40, 150])
def test_integer_costs_are_exactly_optimal(n):
    rng = np.random.default_rng(100 + n)
    cost = rng.integers(0, 1000, (n, n))
    holds, _ = auction(cost)
    r, c = linear_sum_assignment(cost)
    assert cost[np.arange(n), holds].sum() == cost[r, c].sum()


def test_assign100_has_the_published_optimum(shared_data):
    tokens = (shared_data / "assignment/assign100.txt").read_text().split()
    n = int(tokens[0])
    cost = np.array(tokens[1:1 + n * n], dtype=np.int64).reshape(n, n)
    holds, _ = auction(cost)
    assert n == 100 and int(cost[np.arange(n), holds].sum()) == 305


def test_ties_and_bad_input():
    holds, _ = auction(np.zeros((6, 6)))                            # every permutation is optimal
    assert sorted(holds.tolist()) == list(range(6))
    with pytest.raises(ValueError, match="square"):
        auction(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        auction(np.array([[0.0, np.inf], [1.0, 0.0]]))


def test_warm_up_compiles_the_kernel_and_changes_nothing():
    from fleetd.formation.auction import warm_up

    warm_up()
    holds, bids = auction(np.array([[4.0, 1.0], [2.0, 3.0]]))
    assert list(holds) == [1, 0] and bids >= 2
