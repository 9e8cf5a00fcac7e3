"""Formation shapes, their symmetry groups and Pólya's counts (S9), against brute-force orbit
enumeration (Burnside, done by hand here) and known closed forms."""
import itertools
import math
from fractions import Fraction

import numpy as np
import pytest

from fleetd.formation.polya import (
    act,
    count_configurations,
    cycle_index,
    format_cycle_index,
    representatives,
    type_counts_of,
)
from fleetd.formation.shapes import SHAPES, shape
from fleetd.formation.symmetry import is_group, stabiliser, symmetry_group


def _orbits_by_brute_force(group, robot_types):
    """The classes of all arrangements under the group, found by walking each orbit."""
    seen, classes = set(), []
    for c in set(itertools.permutations(robot_types)):
        if c in seen:
            continue
        orbit = {act(g, c) for g in group}
        seen |= orbit
        classes.append(orbit)
    return classes


@pytest.mark.parametrize("name", list(SHAPES))
@pytest.mark.parametrize("n", range(1, 10))
def test_slots_are_spaced_apart_with_the_leader_at_the_origin(name, n):
    s = shape(name).slots(n, 2.0)
    assert s.shape == (n, 2) and tuple(s[0]) == (0.0, 0.0)
    if n > 1:
        d = np.linalg.norm(s[:, None] - s[None], axis=2) + np.eye(n) * 1e9
        assert d.min() == pytest.approx(2.0, abs=1e-9)     # neighbours exactly `spacing` apart, none closer
    g = symmetry_group(s)
    assert g[0] == tuple(range(n)) and is_group(g)
    for perm in g:                                        # each really is an isometry of the slots
        q = s - s.mean(axis=0)
        d0 = np.linalg.norm(q[:, None] - q[None], axis=2)
        assert np.allclose(d0, d0[np.ix_(perm, perm)])


@pytest.mark.parametrize("name,n,order,heading_order", [
    ("circle", 6, 12, 2), ("circle", 5, 10, 2), ("grid", 9, 8, 2), ("grid", 4, 8, 2), ("diamond", 4, 8, 2),
    ("wedge", 5, 2, 2), ("wedge", 4, 1, 1), ("column", 4, 2, 1), ("line", 5, 2, 2), ("line", 4, 2, 2)])
def test_symmetry_group_orders(name, n, order, heading_order):
    s = shape(name).slots(n, 2.0)
    assert len(symmetry_group(s)) == order
    assert len(symmetry_group(s, heading=True)) == heading_order


def test_cycle_index_of_the_square_is_the_textbook_one():
    z = cycle_index(symmetry_group(shape("grid").slots(4, 1.0)))
    assert z == {(4,): Fraction(1, 4), (2, 2): Fraction(3, 8), (2, 1, 1): Fraction(1, 4), (1, 1, 1, 1): Fraction(1, 8)}
    assert format_cycle_index(z) == "1/8 (2 a4 + 3 a2^2 + 2 a1^2 a2 + a1^4)"


@pytest.mark.parametrize("n,bracelets", [(1, 2), (2, 3), (3, 4), (4, 6), (5, 8), (6, 13), (7, 18), (8, 30)])
def test_two_colour_bracelets_on_a_ring(n, bracelets):
    """OEIS A000029: necklaces of n beads in 2 colours, turning over allowed."""
    g = symmetry_group(shape("circle").slots(n, 1.0))
    assert sum(count_configurations(g, [k, n - k]) for k in range(n + 1)) == bracelets


@pytest.mark.parametrize("name", list(SHAPES))
@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_polya_counts_match_brute_force_orbits(name, n):
    slots = shape(name).slots(n, 2.0)
    for heading in (False, True):
        group = symmetry_group(slots, heading=heading)
        kinds = {
            "all robots distinct": list(range(n)),
            "one leader, identical followers": ["L"] + ["F"] * (n - 1),
            "two kinds": ["A"] * (n // 2) + ["B"] * (n - n // 2),
        }
        for types in kinds.values():
            classes = _orbits_by_brute_force(group, types)
            assert count_configurations(group, type_counts_of(types)) == len(classes)
            reps = representatives(group, types)
            assert len(reps) == len(classes)
            assert all(sum(r in orbit for r in reps) == 1 for orbit in classes)   # one in each class


def test_distinct_robots_on_a_free_action_give_n_factorial_over_the_order():
    g = symmetry_group(shape("circle").slots(7, 1.0))
    assert count_configurations(g, [1] * 7) == math.factorial(7) // 14


def test_the_leader_fixed_at_its_slot():
    """Up to the symmetries that keep the leader's slot, with 4 distinct followers on a 5-wedge:
    the mirror pairs them, so 4!/2 configurations."""
    g = stabiliser(symmetry_group(shape("wedge").slots(5, 2.0)), 0)
    assert len(g) == 2
    assert count_configurations(g, [1] * 5) == math.factorial(5) // 2
    followers_only = [tuple(x - 1 for x in p[1:]) for p in g]
    assert count_configurations(followers_only, [1] * 4) == 12


def test_bad_type_counts_and_too_many_arrangements_are_refused():
    g = symmetry_group(shape("circle").slots(4, 1.0))
    with pytest.raises(ValueError, match="add up"):
        count_configurations(g, [2, 1])
    with pytest.raises(ValueError, match="arrangements"):
        representatives(symmetry_group(shape("line").slots(12, 1.0)), list(range(12)))
    with pytest.raises(ValueError, match="unknown formation"):
        shape("blob")
