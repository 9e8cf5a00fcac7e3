"""The group's formation as the station holds it (S9, S10): the current shape, which follower
fills which slot, and the automatic choice of shape from the room ahead.

Pure (no clock, no I/O): the station passes in times, poses and the obstacle layers.  Slots
are offsets in the leader's frame (x forward, y left, m) from `fleetd.formation.shapes`; the
followers are assigned to them by the auction (`fleetd.formation.auction`) around a base pose
(the re-forming anchor, or the leader), and the assignment is kept until it is reset (a new
re-form) or the set of followers changes.  With ``auto`` on, `choose` measures the room on
each side of the route ahead and of the leader's trail behind and asks `FormationChooser`.
`place` puts the slots in the world in the configured frame (``mission.formation_frame``:
along the leader's trail, `fleetd.formation.trail`, or rigid in the leader's frame).
"""
from __future__ import annotations

import numpy as np

from agents.geometry import Pose
from fleetd.config import MissionConfig, PlanningConfig
from fleetd.formation.auction import assign_slots
from fleetd.formation.choice import FormationChooser, free_sides_along
from fleetd.formation.shapes import shape
from fleetd.formation.trail import Trail
from fleetd.mapping.occupancy import clearance_lookup
from fleetd.mapping.world_map import WorldMap
from fleetd.planning.route import world_grid

Point = tuple[float, float]
TRAIL_M = 60.0      # the leader's trail kept (for slots along it and the width behind the group)


class GroupFormation:
    def __init__(self, mission: MissionConfig, planning: PlanningConfig, world: WorldMap):
        self.mission, self.planning, self.world = mission, planning, world
        self.name = mission.formation
        self.auto = mission.formation_auto
        self.changes: list[tuple[float, str]] = [(0.0, self.name)]   # (time, shape) as it changed
        self.chooser = FormationChooser(mission.formation_preference, mission.robot_radius_m, mission.formation_margin_m,
                                        mission.formation_hysteresis_m,
                                        current=self.name if self.name in mission.formation_preference else "")
        self.free_sides_m: tuple[float, float] | None = None   # the last room left / right the choice saw
        self._assignment: dict[str, int] = {}     # follower id -> index among the followers' slots
        self.trail = Trail(length_m=TRAIL_M)
        # Where the group last finished forming and the shape's length then (the trail restarts there).
        self.formed_at: tuple[Pose, float] | None = None
        self._obstacle_grid: np.ndarray | None = None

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
        self.trail.add(leader.x, leader.y)

    def formed(self, anchor: Pose, n: int) -> None:
        """The group of ``n`` stands formed around ``anchor``: the trail restarts as the straight line
        it stands on (as long as the shape, so the width behind it is measured where it stands)."""
        self.formed_at = (anchor, shape(self.name).length_m(n, self.mission.spacing_m))
        self.trail.reset_straight(*self.formed_at)

    def place(self, leader: Pose, v_mps: float, omega_radps: float,
              offsets: dict[str, Point]) -> dict[str, tuple[Pose, float, float]]:
        """Each follower's slot in the world and how it moves (pose, v_ref m/s, omega_ref rad/s), from
        its offset (leader frame) in ``mission.formation_frame``, for a leader moving at (v, omega)."""
        if self.mission.formation_frame == "trail":
            return {rid: (Pose(p.x, p.y, p.yaw), v_mps, v_mps * p.curvature)
                    for rid, p in self.trail.place(leader, offsets).items()}
        return {rid: (Pose(*leader.compose(dx, dy), leader.yaw), v_mps, omega_radps)
                for rid, (dx, dy) in offsets.items()}

    def obstacles(self, extra_blocked: list[np.ndarray] = ()) -> np.ndarray:
        """The map's obstacle cells (not inflated) on the planning grid, with ``extra_blocked`` masks
        of the same grid (the lidar's, the drone map's) added."""
        if self._obstacle_grid is None:
            self._obstacle_grid = world_grid(self.world, self.planning.res_m, 0.0).blocked
        blocked = self._obstacle_grid
        for mask in extra_blocked:
            if mask.shape == blocked.shape:
                blocked = blocked | mask
        return blocked

    def clearance(self, extra_blocked: list[np.ndarray] = ()):
        """World points (n x 2) -> distance (m) to the nearest obstacle of `obstacles`."""
        return clearance_lookup(self.obstacles(extra_blocked), self.planning.res_m, self.world.x_min, self.world.y_min)

    def choose(self, leader: Pose, route: list[Point], n: int, extra_blocked: list[np.ndarray] = ()) -> str:
        """The chooser's pick for the least room on each side of the route ahead (``formation_lookahead_m``)
        and of the leader's trail for the longest preferred shape's length; ``extra_blocked``:
        obstacle masks on the same grid (the lidar's, the drone map's)."""
        m, pc = self.mission, self.planning
        blocked = self.obstacles(extra_blocked)
        x0, y0 = self.world.x_min, self.world.y_min
        here = [(leader.x, leader.y)]
        ahead_l, ahead_r = free_sides_along(blocked, pc.res_m, x0, y0, here + list(route), m.formation_lookahead_m)
        behind_m = max(shape(s).length_m(n, m.spacing_m) for s in self.chooser.preference) + m.spacing_m
        # Walked backwards, the trail's left is the group's right.
        behind_r, behind_l = free_sides_along(blocked, pc.res_m, x0, y0, self.trail.behind(leader, behind_m), behind_m)
        self.free_sides_m = (min(ahead_l, behind_l), min(ahead_r, behind_r))
        return self.chooser.choose(*self.free_sides_m, n, m.spacing_m)

    @property
    def free_width_m(self) -> float | None:
        """The narrowest free width the choice last saw (left + right of the route)."""
        return sum(self.free_sides_m) if self.free_sides_m is not None else None
