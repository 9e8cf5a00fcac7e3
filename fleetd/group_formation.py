"""The group's formation as the station holds it (S9, S10): the current shape, which follower
fills which slot, and the automatic choice of shape from the room ahead.

Pure (no clock, no I/O): the station passes in times, poses and the obstacle layers.  Slots
are offsets in the leader's frame (x forward, y left, m) from `fleetd.formation.shapes`; the
followers are assigned to them by the auction (`fleetd.formation.auction`) around a base pose
(the re-forming anchor, or the leader), and the assignment is kept until it is reset (a new
re-form) or the set of followers changes.  With ``auto`` on, `choose` measures the free width
along the route ahead and the leader's trail behind and asks `FormationChooser`.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from agents.geometry import Pose
from fleetd.config import MissionConfig, PlanningConfig
from fleetd.formation.auction import assign_slots
from fleetd.formation.choice import FormationChooser, free_width_along
from fleetd.formation.shapes import shape
from fleetd.mapping.world_map import WorldMap
from fleetd.planning.route import world_grid

Point = tuple[float, float]
TRAIL_POINTS = 160      # the leader's trail kept for the width behind it (0.25 m apart: 40 m)


class GroupFormation:
    def __init__(self, mission: MissionConfig, planning: PlanningConfig, world: WorldMap):
        self.mission, self.planning, self.world = mission, planning, world
        self.name = mission.formation
        self.auto = mission.formation_auto
        self.changes: list[tuple[float, str]] = [(0.0, self.name)]   # (time, shape) as it changed
        self.chooser = FormationChooser(mission.formation_preference, mission.robot_radius_m, mission.formation_margin_m,
                                        mission.formation_hysteresis_m,
                                        current=self.name if self.name in mission.formation_preference else "")
        self.free_width_m: float | None = None   # the last free width the choice saw
        self._assignment: dict[str, int] = {}     # follower id -> index among the followers' slots
        self._trail: deque[Point] = deque()
        self._width_grid: np.ndarray | None = None

    def reset_assignment(self) -> None:
        self._assignment = {}

    def set(self, name: str, now: float) -> bool:
        """Take shape ``name``; whether it changed."""
        shape(name)   # unknown names raise ValueError naming the known ones
        if name == self.name:
            return False
        self.name = name
        self.chooser.current = name
        self.changes.append((now, name))
        self._assignment = {}
        return True

    def offsets(self, followers: list[tuple[str, Point]], base: Pose | None) -> dict[str, Point]:
        """Each follower's slot offset; ``followers``: (id, where it is, world m) in slot-filling order."""
        offs = shape(self.name).slots(len(followers) + 1, self.mission.spacing_m)[1:]
        ids = [rid for rid, _ in followers]
        if set(self._assignment) != set(ids):
            if base is None or not followers:
                self._assignment = {rid: k for k, rid in enumerate(ids)}
            else:
                world = np.array([base.compose(dx, dy) for dx, dy in offs])
                holds, _ = assign_slots(np.array([xy for _, xy in followers]), world)
                self._assignment = {rid: int(k) for rid, k in zip(ids, holds)}
        return {rid: (float(offs[self._assignment[rid]][0]), float(offs[self._assignment[rid]][1])) for rid in ids}

    def remember(self, leader: Pose) -> None:
        """Note where the leader is (its trail is where the group still is)."""
        if not self._trail or math.dist(self._trail[-1], (leader.x, leader.y)) >= 0.25:
            self._trail.append((leader.x, leader.y))
            while len(self._trail) > TRAIL_POINTS:
                self._trail.popleft()

    def choose(self, leader: Pose, route: list[Point], n: int, extra_blocked: list[np.ndarray] = ()) -> str:
        """The chooser's pick for the narrowest free width on the route ahead (``formation_lookahead_m``)
        and along the leader's trail for the longest preferred shape's length; ``extra_blocked``:
        obstacle masks on the same grid (the lidar's, the drone map's)."""
        m, pc = self.mission, self.planning
        if self._width_grid is None:
            self._width_grid = world_grid(self.world, pc.res_m, 0.0).blocked
        blocked = self._width_grid
        for mask in extra_blocked:
            if mask.shape == blocked.shape:
                blocked = blocked | mask
        x0, y0 = self.world.x_min, self.world.y_min
        here = [(leader.x, leader.y)]
        ahead = free_width_along(blocked, pc.res_m, x0, y0, here + list(route), m.formation_lookahead_m)
        behind_m = max(shape(s).length_m(n, m.spacing_m) for s in self.chooser.preference) + m.spacing_m
        behind = free_width_along(blocked, pc.res_m, x0, y0, here + list(reversed(self._trail)), behind_m)
        self.free_width_m = min(ahead, behind)
        return self.chooser.choose(self.free_width_m, n, m.spacing_m)
