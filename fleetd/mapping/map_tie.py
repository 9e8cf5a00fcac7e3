"""Tying the drone's map to the robots' world by S5: the leader's SLAM map matched on it.

The drone's map is placed by its telemetry (`fleetd.mapping.georeference`): the drone's
GNSS offset and compass error move and turn it against the world the robots localise in,
and an altitude error scales it.  Every ``period_s`` the leader's recent SLAM map (its
last ``keyframes`` keyframes, at ``res_m``) is matched on the drone's obstacles over the
same area, as currently tied (`match_maps`, S5).  The answer T lays the SLAM map on the
drone map; its inverse is the correction of the tie, so the new tie is T⁻¹ ∘ tie.
A correction is refused (and the tie kept) when S5 refuses, or when it would move the
map by more than ``max_correction_m`` at the local map's centre, or leave it turned by more
than ``max_rotation_deg`` or scaled by more than ``max_scale_change``: a match that far off is
more likely wrong (or the SLAM map turned by its own drift) than the telemetry; and when the SLAM map itself may be more than
``max_local_std_m`` off the world (its start's error plus its drift since the last loop
closure, `LeaderSlam`), for then its drift would be written into the drone map.  Each answer
is absolute (against the map as tied now), so errors do not add up from one tie to the next.

Frames: ``survey`` is the drone's telemetry world, ``world`` the robots'; the tie maps
survey -> world (`Similarity2D`, metres and radians).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from fleetd.mapping.map_matching import MapMatchRefused, MatchParams, Similarity2D, compose, match_maps
from fleetd.mapping.occupancy import OccupancyGrid


@dataclass(frozen=True)
class MapTieParams:
    """Config: ``mapping.tie``."""

    enabled: bool = True
    period_s: float = field(default=10.0, metadata={"gt": 0})        # of frame time, between matches
    keyframes: int = field(default=100, metadata={"ge": 10})         # the SLAM's newest, for the local map
    range_m: float = field(default=10.0, metadata={"gt": 0})          # their beams, drawn this far
    res_m: float = field(default=0.1, metadata={"gt": 0})
    margin_m: float = field(default=4.0, metadata={"ge": 0})         # the drone map around the local one
    max_correction_m: float = field(default=6.0, metadata={"gt": 0})
    # A tie turning or scaling the drone map by more than this (a compass is off by a few degrees,
    # a barometer by a few per cent) is a wrong match or a SLAM map turned by its own drift.
    max_rotation_deg: float = field(default=5.0, metadata={"gt": 0})
    max_scale_change: float = field(default=0.05, metadata={"gt": 0})
    # The SLAM map is the reference only while it is surer than this of where it is in the world
    # (1-sigma, m: its start, plus its drift since the last loop closure); else its own drift
    # would be written into the drone map.
    max_local_std_m: float = field(default=0.5, metadata={"gt": 0})
    match: MatchParams = MatchParams()


class DroneMap(Protocol):
    tie: Similarity2D

    def obstacle_grid(self, box_m: tuple[float, float, float, float], res_m: float) -> OccupancyGrid: ...


@dataclass(frozen=True)
class TieOutcome:
    """One attempt: the tie it leaves (new or kept), S5's confidence, and why not, when refused."""

    stamp_s: float
    tied: bool
    tie: Similarity2D
    confidence: float = 0.0
    pairs: int = 0
    correction_m: float = 0.0            # how far the correction moved the local map's centre
    reason: str = ""


class MapTie:
    def __init__(self, params: MapTieParams = MapTieParams()):
        self.params = params
        self.last: TieOutcome | None = None          # the last attempt
        self.answered: TieOutcome | None = None      # the last that tied
        self.tied = 0
        self.refused = 0
        self._due = -math.inf

    def due(self, stamp_s: float) -> bool:
        return self.params.enabled and stamp_s >= self._due

    def match(self, local: OccupancyGrid, drone: DroneMap, stamp_s: float, local_std_m: float = 0.0) -> TieOutcome:
        """Match the SLAM map ``local`` (world frame, ``local_std_m`` off it at 1-sigma) on ``drone``
        (its layers, as tied now)."""
        p = self.params
        self._due = stamp_s + p.period_s
        if local_std_m > p.max_local_std_m:
            return self._refuse(stamp_s, drone.tie, f"the SLAM map may be {local_std_m:.2f} m off the world "
                                                    f"(1-sigma; at most {p.max_local_std_m:g} m to tie to it)", 0.0)
        rows, cols = local.shape
        x0, y0 = local.x0_m - p.margin_m, local.y0_m - p.margin_m
        box = (x0, y0, local.x0_m + cols * local.res_m + p.margin_m, local.y0_m + rows * local.res_m + p.margin_m)
        try:
            found = match_maps(local, drone.obstacle_grid(box, p.res_m), Similarity2D(), p.match)
        except MapMatchRefused as exc:
            return self._refuse(stamp_s, drone.tie, str(exc), exc.confidence)
        correction = found.transform.inverse()
        centre = np.array([[local.x0_m + cols * local.res_m / 2, local.y0_m + rows * local.res_m / 2]])
        moved = float(np.linalg.norm(correction.apply(centre) - centre))
        if moved > p.max_correction_m:
            return self._refuse(stamp_s, drone.tie, f"the correction moves the map {moved:.1f} m "
                                                    f"(at most {p.max_correction_m:g} m believed)", found.confidence)
        tie = compose(correction, drone.tie)
        turn = math.degrees(abs(math.remainder(tie.theta_rad, math.tau)))
        if turn > p.max_rotation_deg or abs(tie.scale - 1.0) > p.max_scale_change:
            return self._refuse(stamp_s, drone.tie, f"the tie would turn the map {turn:.1f} deg and scale it "
                                                    f"x{tie.scale:.3f} (at most {p.max_rotation_deg:g} deg, "
                                                    f"{p.max_scale_change:.0%} believed)", found.confidence)
        self.tied += 1
        self.last = self.answered = TieOutcome(stamp_s, True, tie, found.confidence, found.pairs, moved)
        return self.last

    def refuse(self, stamp_s: float, kept: Similarity2D, why: str, confidence: float = 0.0) -> TieOutcome:
        """An attempt given up before matching (e.g. too little in the local map): counted, not due
        again for ``period_s``."""
        self._due = stamp_s + self.params.period_s
        return self._refuse(stamp_s, kept, why, confidence)

    def _refuse(self, stamp_s: float, kept: Similarity2D, why: str, confidence: float) -> TieOutcome:
        self.refused += 1
        self.last = TieOutcome(stamp_s, False, kept, confidence, reason=why)
        return self.last
