"""`Group`: the group's formation as the station commands it: its shape, which follower fills
which slot, how the followers move while re-forming, and how far each is from its slot.

It composes `GroupFormation` (shape, auction assignment, the choice of shape, slots along the
trail) and, while re-forming, a `ReformMotion` (direct, the thesis's yield rule, or CAPT) from
where the followers are to their slots around the re-forming anchor.  It records each change
of shape (by the operator or the automatic choice, with the room it saw) and each new
assignment of robots to slots.

Slots are world poses (ENU m, rad) with the reference velocity of the slot itself.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from agents.geometry import Pose
from fleetd.config import MissionConfig, PlanningConfig
from fleetd.formation import auction
from fleetd.formation.shapes import shape
from fleetd.mapping.world_map import WorldMap
from fleetd.station.events import EventLog, FormationChosen, RobotsAssigned
from fleetd.station.fleet import RobotRecord
from fleetd.station.group_formation import GroupFormation
from fleetd.station.reform_motion import LEADER, PARKED, ReformMotion
from fleetd.station.speed_governor import lag_factor

Point = tuple[float, float]
CHOOSE_PERIOD_S = 0.5      # how often the automatic formation choice looks at the room ahead
REFORM_SPEED_SHARE = 0.6   # CAPT's lines are timed for this share of the followers' top speed (they must also turn)


@dataclass(frozen=True)
class Slot:
    pose: Pose
    v_ref: float = 0.0
    omega_ref: float = 0.0
    speed_limit: float = 1.0


def pose_of(rec: RobotRecord) -> Pose:
    p = rec.state.pose
    return Pose(p.x_m, p.y_m, p.yaw_rad)


def _passes_near(points: list[Point], a: Point, b: Point, keep_m: float) -> bool:
    """Whether the straight way from ``a`` to ``b`` (world m) comes within ``keep_m`` of one of ``points``."""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    n2 = dx * dx + dy * dy
    for px, py in points:
        t = 0.0 if n2 < 1e-12 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / n2))
        if math.hypot(ax + t * dx - px, ay + t * dy - py) < keep_m:
            return True
    return False


def hold(rec: RobotRecord) -> Slot:
    """Stay where it is, facing as now."""
    return Slot(pose_of(rec), speed_limit=0.0)


class Group:
    def __init__(self, mission: MissionConfig, planning: PlanningConfig, world: WorldMap, events: EventLog):
        self.cfg = mission
        self.formation = GroupFormation(mission, planning, world)
        # Work the first re-form would otherwise do inside a tick: compile the auction, grid the map.
        auction.warm_up()
        self.formation.obstacles()
        self._events = events
        self.anchor: Pose | None = None          # where the group re-forms (the leader, facing the goal)
        self.reform: ReformMotion | None = None   # how the followers move while re-forming
        self.slot_errors: dict[str, float] = {}  # each follower's distance to its slot (m)
        # each follower's slot in the world (m): while re-forming its final slot, not the point it is sent
        self.slot_targets: dict[str, tuple[float, float]] = {}
        self._chosen_at = -math.inf
        self._assigned: dict[str, tuple[float, float]] = {}

    @property
    def shape(self) -> str:
        return self.formation.name

    @property
    def auto(self) -> bool:
        return self.formation.auto

    def set_auto(self) -> None:
        """Let the station choose the shape from the room ahead (from the next look on)."""
        self.formation.auto = True
        self._chosen_at = -math.inf

    def set_shape(self, name: str, now: float, by: str) -> bool:
        """Take shape ``name`` (``by``: "operator" turns the automatic choice off); whether it changed."""
        shape(name)   # unknown names raise ValueError naming the known ones
        self.formation.auto = by == "auto"
        previous = self.formation.name
        if not self.formation.set(name, now):
            return False
        sides = self.formation.free_sides_m if by == "auto" else None
        self._events.record(FormationChosen(name, previous, by, *(sides or (None, None))), now)
        return True

    def due_choice(self, now: float) -> bool:
        """Is it time for the automatic choice to look at the room ahead again?"""
        if not self.formation.auto or now - self._chosen_at < CHOOSE_PERIOD_S:
            return False
        self._chosen_at = now
        return True

    # -- transitions of the coordinator ----------------------------------------------------
    def formed(self, n: int) -> None:
        """The re-form finished: the group of ``n`` stands formed around the anchor."""
        if self.anchor is not None:
            self.formation.formed(self.anchor, n)

    def leave_reform(self) -> None:
        self.reform = None
        self.anchor = None

    def enter_reform(self) -> None:
        """A new re-form: a new anchor (set at the next tick) and a new assignment against it."""
        self.reform = None
        self.anchor = None
        self.formation.reset_assignment()

    # -- slots ---------------------------------------------------------------------------
    def offsets(self, leader: RobotRecord | None, followers: list[RobotRecord], now: float) -> dict[str, Point]:
        """Each follower's slot offset (leader's frame, m): the shape filled by the auction around
        the re-forming anchor, or the leader."""
        base = self.anchor or (pose_of(leader) if leader is not None else None)
        offs = self.formation.offsets([(r.robot_id, r.xy) for r in followers], base)
        if offs != self._assigned and offs:
            self._assigned = dict(offs)
            self._events.record(RobotsAssigned(self.shape, tuple((rid, dx, dy) for rid, (dx, dy) in sorted(offs.items()))),
                                now)
        return offs

    def reform_slots(self, leader: RobotRecord, followers: list[RobotRecord], goal: Point | None, now: float,
                     seen: list[np.ndarray], parked: list[Point] = ()) -> dict[str, Slot]:
        """Re-forming: the leader holds the anchor (its pose, facing ``goal``), the followers move to
        their slots around it as ``mission.reform_mode`` says; ``seen``: obstacle masks of the layer;
        ``parked``: robots standing outside the group (world m), kept clear of by ``guarded``."""
        m = self.cfg
        lp = pose_of(leader)
        if self.anchor is None:
            yaw = math.atan2(goal[1] - lp.y, goal[0] - lp.x) if goal and lp.distance_to(*goal) > 0.5 else lp.yaw
            self.anchor = Pose(lp.x, lp.y, yaw)
            self.formation.reset_assignment()   # assign the slots around this anchor
        anchor = self.anchor
        slots = {leader.robot_id: Slot(anchor, speed_limit=m.leader_speed_mps)}
        offsets = self.offsets(leader, followers, now)
        here = {rec.robot_id: rec.xy for rec in followers}
        goals = {rec.robot_id: anchor.compose(*offsets[rec.robot_id]) for rec in followers}
        if self.reform is None or set(self.reform.ids) != set(goals):
            self.reform = ReformMotion(m.reform_mode, here, goals, now, m.follower_speed_mps * REFORM_SPEED_SHARE,
                                       m.reform_safety_m, m.robot_radius_m, self.formation.clearance(seen),
                                       m.robot_radius_m + m.formation_margin_m, anchor=(anchor.x, anchor.y))
        by_id = {rec.robot_id: rec for rec in followers}
        standing = {f"{PARKED}{k}": xy for k, xy in enumerate(parked)}
        for rid, t in self.reform.targets(now, {**here, LEADER: leader.xy, **standing}).items():
            yaw = by_id[rid].state.pose.yaw_rad if t.hold else anchor.yaw if t.yaw is None else t.yaw
            slots[rid] = Slot(Pose(t.x, t.y, yaw), t.v_ref, 0.0, m.follower_speed_mps)
        self._record_errors(followers, slots)
        self.slot_targets = {rid: (float(g[0]), float(g[1])) for rid, g in goals.items()}
        return slots

    def reform_done(self, followers: list[RobotRecord], now: float) -> tuple[bool, tuple[str, ...]]:
        """Whether the re-form is over, and who is still short of its slot: over when CAPT's lines (if
        any) have arrived and every follower is at its final slot, or when nobody has come nearer
        its slot for ``mission.reform_stall_s`` (keeping formation takes the rest of the way)."""
        if self.reform is None or not self.reform.finished(now):
            return False, ()
        here = {rec.robot_id: rec.xy for rec in followers}
        stalled = self.reform.stalled(now, here, self.cfg.reform_stall_s)
        short = self.reform.short_of_slot(here)
        return not short or stalled, short

    def formation_slots(self, leader: RobotRecord, followers: list[RobotRecord], now: float,
                        reachable: Callable[[Point, Point, list[Point]], Point] | None = None,
                        parked: list[Point] = ()) -> dict[str, Slot]:
        """Keeping formation: each follower's slot around the leader's reported pose, moving with it;
        ``reachable(slot, follower, other robots)`` (world m) moves a slot its follower cannot reach,
        the robots standing outside the group (``parked``) counting among the others."""
        offsets = self.offsets(leader, followers, now)
        placed = self.formation.place(pose_of(leader), leader.state.v_mps, leader.state.omega_radps, offsets)
        if reachable is not None:
            where = {rec.robot_id: rec.xy for rec in followers}
            everyone = {**where, leader.robot_id: leader.xy}
            placed = {rid: (Pose(*reachable((pose.x, pose.y), where[rid],
                                            [xy for r, xy in everyone.items() if r != rid] + list(parked)), pose.yaw), v, w)
                      if rid in where else (pose, v, w) for rid, (pose, v, w) in placed.items()}
        slots = {rid: Slot(pose, v, w, self.cfg.follower_speed_mps) for rid, (pose, v, w) in placed.items()}
        if parked:       # a follower whose way to its slot passes a robot standing outside the group waits
            keep = max(self.cfg.reform_safety_m, 2 * self.cfg.robot_radius_m + self.cfg.formation_margin_m)
            for rec in followers:
                slot = slots.get(rec.robot_id)
                if slot is not None and _passes_near(list(parked), rec.xy, (slot.pose.x, slot.pose.y), keep):
                    slots[rec.robot_id] = hold(rec)
        self._record_errors(followers, slots)
        return slots

    def leader_speed_factor(self) -> float:
        """How fast the leader may go (share of its speed): 1 while every follower is within
        ``lag_slowdown_m`` of its slot, falling to 0 at ``lag_stop_m``."""
        return lag_factor(max(self.slot_errors.values(), default=0.0), self.cfg.lag_slowdown_m, self.cfg.lag_stop_m)

    def _record_errors(self, followers: list[RobotRecord], slots: dict[str, Slot]) -> None:
        self.slot_errors = {rec.robot_id: pose_of(rec).distance_to(slots[rec.robot_id].pose.x, slots[rec.robot_id].pose.y)
                            for rec in followers if rec.robot_id in slots}
        self.slot_targets = {rec.robot_id: (slots[rec.robot_id].pose.x, slots[rec.robot_id].pose.y)
                             for rec in followers if rec.robot_id in slots}

    def clear_errors(self) -> None:
        self.slot_errors = {}
        self.slot_targets = {}
