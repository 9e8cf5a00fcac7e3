"""Pólya enumeration of robot-to-slot configurations (S9).

A configuration puts one robot in each slot of a formation; two configurations are the same
when a symmetry of the formation carries one onto the other.  Robots are told apart by
their *type*: all different (every robot its own type), or e.g. one leader and n-1
interchangeable followers.  A configuration is then a colouring of the slots with the
types, using each type as many times as there are robots of it.

Pólya's theorem counts them from the group's **cycle index**
Z(G) = 1/|G| Σ_g Π_k a_k^{c_k(g)} (c_k(g): the number of k-cycles of g): substitute
a_k = Σ_t x_t^k and read off the coefficient of Π_t x_t^{m_t}.  For one permutation that
coefficient is the number of ways to give every cycle a type so that type t covers m_t
slots (`_fixed`); the count is their mean over the group.

`representatives` generates one configuration per class: the lexicographically smallest of
its orbit, found among all arrangements of the types (so for small groups only: it refuses
more than ``limit`` arrangements).  Permutations are as in `fleetd.formation.symmetry`.
"""
from __future__ import annotations

import math
from collections import Counter
from fractions import Fraction
from functools import lru_cache
from typing import Hashable, Iterator, Sequence

from fleetd.formation.symmetry import Perm, cycles

CycleType = tuple[int, ...]   # cycle lengths, longest first


def cycle_index(group: Sequence[Perm]) -> dict[CycleType, Fraction]:
    """Z(G) as {cycle type: coefficient}; the coefficients sum to 1."""
    counts = Counter(tuple(cycles(g)) for g in group)
    return {t: Fraction(k, len(group)) for t, k in sorted(counts.items(), reverse=True)}


def format_cycle_index(z: dict[CycleType, Fraction]) -> str:
    """Z(G) written out, e.g. ``1/8 (a1^4 + 2 a1^2 a2 + 3 a2^2 + 2 a4)``."""
    denom = math.lcm(*(c.denominator for c in z.values()))
    terms = []
    for t, c in z.items():
        k = c * denom
        powers = Counter(t)
        mono = " ".join(f"a{length}" + (f"^{e}" if e > 1 else "") for length, e in sorted(powers.items()))
        terms.append((f"{k} " if k != 1 else "") + mono)
    return f"1/{denom} (" + " + ".join(terms) + ")"


def _fixed(cycle_type: CycleType, type_counts: tuple[int, ...]) -> int:
    """Colourings fixed by a permutation of this cycle type, type t used m_t times: the
    coefficient of Π x_t^{m_t} in Π_cycles (Σ_t x_t^len)."""

    @lru_cache(maxsize=None)
    def ways(i: int, left: tuple[int, ...]) -> int:
        if i == len(cycle_type):
            return int(not any(left))
        k, total = cycle_type[i], 0
        for t, m in enumerate(left):
            if m >= k:
                total += ways(i + 1, left[:t] + (m - k,) + left[t + 1:])
        return total

    return ways(0, tuple(type_counts))


def count_configurations(group: Sequence[Perm], type_counts: Sequence[int]) -> int:
    """Distinct configurations up to the group, with ``type_counts[t]`` robots of type t
    (their sum is the number of slots)."""
    n = len(group[0])
    if sum(type_counts) != n or any(m < 0 for m in type_counts):
        raise ValueError(f"type counts {list(type_counts)} must be >= 0 and add up to the {n} slots")
    z = cycle_index(group)
    if all(m == 1 for m in type_counts):
        # every robot its own type: only the identity fixes an arrangement (all n! of them)
        return math.factorial(n) * int(z.get((1,) * n, 0) * len(group)) // len(group)
    states = math.prod(m + 1 for m in type_counts)
    if states > 2_000_000:
        raise ValueError(f"{len(type_counts)} types of robot are too many to count this way ({states} states)")
    total = sum(c * _fixed(t, tuple(type_counts)) for t, c in z.items())
    assert total.denominator == 1, "Pólya's count must be a whole number"
    return int(total)


def type_counts_of(robot_types: Sequence[Hashable]) -> list[int]:
    """How many robots of each type, e.g. ``["leader", "follower", "follower"]`` -> [1, 2]."""
    return list(Counter(robot_types).values())


def _arrangements(items: list) -> Iterator[tuple]:
    """Distinct orderings of a multiset, in lexicographic order."""
    a = sorted(items)
    while True:
        yield tuple(a)
        i = len(a) - 2
        while i >= 0 and a[i] >= a[i + 1]:
            i -= 1
        if i < 0:
            return
        j = len(a) - 1
        while a[j] <= a[i]:
            j -= 1
        a[i], a[j] = a[j], a[i]
        a[i + 1:] = reversed(a[i + 1:])


def act(g: Perm, colouring: tuple) -> tuple:
    """The colouring moved by g: what was in slot s is now in slot g[s]."""
    out = [None] * len(colouring)
    for s, c in enumerate(colouring):
        out[g[s]] = c
    return tuple(out)


def representatives(group: Sequence[Perm], robot_types: Sequence, limit: int = 200_000) -> list[tuple]:
    """One configuration per class (slot -> robot type; give each robot its own type to place
    individual robots): the smallest of its orbit, in lexicographic order."""
    counts = Counter(robot_types)
    arrangements = math.factorial(len(robot_types))
    for m in counts.values():
        arrangements //= math.factorial(m)
    if arrangements > limit:
        raise ValueError(f"{arrangements} arrangements to look through (limit {limit}); count them with "
                         f"count_configurations instead")
    return [c for c in _arrangements(list(robot_types)) if all(act(g, c) >= c for g in group)]
