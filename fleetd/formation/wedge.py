"""The wedge (V) formation: the leader at the apex, followers on two arms behind it.

Offsets are in the leader's frame (x forward, y left), metres.  Follower k = 1, 2, ...
sits on row ceil(k/2), alternating left and right, ``spacing_m`` apart along an arm that
makes ``half_angle_rad`` with the leader's backward axis.
"""
from __future__ import annotations

import math


def wedge_offsets(n_followers: int, spacing_m: float, half_angle_rad: float = math.pi / 4) -> list[tuple[float, float]]:
    if n_followers < 0 or spacing_m <= 0:
        raise ValueError("need n_followers >= 0 and spacing_m > 0")
    out = []
    for k in range(1, n_followers + 1):
        row = (k + 1) // 2
        side = 1.0 if k % 2 else -1.0
        out.append((-row * spacing_m * math.cos(half_angle_rad), side * row * spacing_m * math.sin(half_angle_rad)))
    return out
