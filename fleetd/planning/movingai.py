"""The Moving AI benchmark formats (Sturtevant 2012): ``.map`` grids and ``.map.scen`` problems.

A map is ``type octile``, ``height H``, ``width W``, ``map``, then H rows of W characters:
``.`` ``G`` ``S`` are passable, ``@`` ``O`` ``T`` ``W`` are not.  A scenario file is
``version 1`` then one problem per line: bucket, map, width, height, start x, start y,
goal x, goal y, optimal length (x is the column, y the row from the top).

Parsers of the files' text only; `fleetd.datasets.movingai.load` reads the files.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PASSABLE = frozenset(".GS")


@dataclass(frozen=True)
class Problem:
    bucket: int
    start: tuple[int, int]      # (row, col)
    goal: tuple[int, int]
    optimal: float


def parse_map(text: str, source: str = "map") -> np.ndarray:
    """The blocked mask (uint8, 1 = blocked; row 0 is the map's first line)."""
    lines = text.splitlines()
    head = {}
    i = 0
    while i < len(lines) and lines[i].strip() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            head[parts[0]] = parts[1]
        i += 1
    try:
        h, w = int(head["height"]), int(head["width"])
    except (KeyError, ValueError):
        raise ValueError(f"{source}: a Moving AI map needs 'height N' and 'width N' before 'map'") from None
    rows = lines[i + 1:i + 1 + h]
    if len(rows) != h or any(len(r) < w for r in rows):
        raise ValueError(f"{source}: expected {h} rows of {w} characters after 'map'")
    return np.array([[ch not in PASSABLE for ch in row[:w]] for row in rows], dtype=np.uint8)


def parse_scen(text: str, source: str = "scen") -> list[Problem]:
    out = []
    for n, line in enumerate(text.splitlines(), start=1):
        parts = line.split("\t") if "\t" in line else line.split()
        if not parts or parts[0] == "version":
            continue
        if len(parts) != 9:
            raise ValueError(f"{source}:{n}: expected 9 fields, got {len(parts)}")
        try:
            b, sx, sy, gx, gy = (int(parts[k]) for k in (0, 4, 5, 6, 7))
            opt = float(parts[8])
        except ValueError:
            raise ValueError(f"{source}:{n}: fields 1 and 5-8 must be integers, field 9 a number") from None
        out.append(Problem(b, (sy, sx), (gy, gx), opt))
    return out
