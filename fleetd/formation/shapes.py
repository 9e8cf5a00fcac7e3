"""The formation shapes (S9): slot offsets in the leader's frame for any group size.

Offsets are metres in the leader's frame (x forward, y left); slot 0 is the leader's, at
(0, 0), and the others follow in a fixed order (the order the station fills them when it
does not assign, and the order `fleetd.formation.polya` numbers slots in).  ``spacing_m`` is
the distance between neighbouring slots.

| shape | slots |
|---|---|
| ``wedge`` | a V opening backwards, the leader at the apex (`wedge_offsets`) |
| ``column`` | one behind the other (a convoy): the narrowest |
| ``line`` | line abreast, the leader in the middle: the shortest |
| ``grid`` | rows of ceil(sqrt(n)) abreast, the leader at the front, centred |
| ``diamond`` | the grid turned 45 degrees, the leader at the front corner |
| ``circle`` | a ring, neighbours ``spacing_m`` apart, the leader at its front |

Each shape's symmetry group (the permutations of its slots that a rotation or reflection of
the plane induces) is `fleetd.formation.symmetry.symmetry_group` of its slots.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from fleetd.formation.wedge import wedge_offsets


def _wedge(n: int, s: float) -> np.ndarray:
    return np.array([(0.0, 0.0)] + wedge_offsets(n - 1, s))


def _column(n: int, s: float) -> np.ndarray:
    return np.array([(-k * s, 0.0) for k in range(n)])


def _line(n: int, s: float) -> np.ndarray:
    # slots 0, +1, -1, +2, -2, ... out from the leader; an even group has one more on its left
    y = [((k + 1) // 2) * s * (1 if k % 2 else -1) for k in range(n)]
    return np.column_stack([np.zeros(n), y])


def _lattice(n: int) -> list[tuple[int, int]]:
    """(row, column) of n cells filled row by row, ``ceil(sqrt(n))`` a row."""
    m = max(1, math.ceil(math.sqrt(n)))
    return [(k // m, k % m) for k in range(n)]


def _grid(n: int, s: float) -> np.ndarray:
    cells = _lattice(n)
    m = max(1, math.ceil(math.sqrt(n)))
    lead_col = (m - 1) // 2
    pts = [(-r * s, (lead_col - c) * s) for r, c in cells]
    # the leader is the front row's middle cell: move it to slot 0
    k = lead_col if lead_col < n else 0
    pts.insert(0, pts.pop(k))
    return np.array(pts)


def _diamond(n: int, s: float) -> np.ndarray:
    h = s / math.sqrt(2.0)
    return np.array([(-(i + j) * h, (i - j) * h) for i, j in _lattice(n)])


def _circle(n: int, s: float) -> np.ndarray:
    if n == 1:
        return np.zeros((1, 2))
    radius = s / (2.0 * math.sin(math.pi / n))
    a = np.arange(n) * 2.0 * math.pi / n
    # around from the front, alternating left and right so that slot order is symmetric
    order = [0]
    for k in range(1, n):
        order.append((k + 1) // 2 if k % 2 else n - k // 2)
    a = a[order]
    return np.column_stack([radius * np.cos(a) - radius, radius * np.sin(a)])


@dataclass(frozen=True)
class Shape:
    name: str
    make: Callable[[int, float], np.ndarray]
    description: str

    def slots(self, n: int, spacing_m: float) -> np.ndarray:
        """(n, 2) offsets in the leader's frame, metres; row 0 is the leader's (0, 0)."""
        if n < 1 or not spacing_m > 0:
            raise ValueError(f"a {self.name} needs n >= 1 and spacing_m > 0 (got {n}, {spacing_m})")
        out = np.asarray(self.make(n, float(spacing_m)), float)
        return out - out[0]

    def width_m(self, n: int, spacing_m: float) -> float:
        """Extent across the direction of travel (slot centres), metres."""
        y = self.slots(n, spacing_m)[:, 1]
        return float(y.max() - y.min())

    def extent_m(self, n: int, spacing_m: float) -> tuple[float, float]:
        """How far the slot centres reach to the left and to the right of the leader's line (m, >= 0)."""
        y = self.slots(n, spacing_m)[:, 1]
        return max(0.0, float(y.max())), max(0.0, float(-y.min()))

    def length_m(self, n: int, spacing_m: float) -> float:
        """Extent along the direction of travel (slot centres), metres."""
        x = self.slots(n, spacing_m)[:, 0]
        return float(x.max() - x.min())


SHAPES: dict[str, Shape] = {s.name: s for s in (
    Shape("wedge", _wedge, "a V opening backwards, the leader at the apex"),
    Shape("column", _column, "one behind the other (convoy): the narrowest"),
    Shape("line", _line, "line abreast, the leader in the middle: the shortest"),
    Shape("grid", _grid, "rows of ceil(sqrt(n)) abreast, the leader at the front"),
    Shape("diamond", _diamond, "the grid turned 45 degrees, the leader at the front corner"),
    Shape("circle", _circle, "a ring, the leader at its front"),
)}


def shape(name: str) -> Shape:
    try:
        return SHAPES[name]
    except KeyError:
        raise ValueError(f"unknown formation {name!r}; known: {', '.join(SHAPES)}") from None
