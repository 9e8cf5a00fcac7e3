"""`Station`: the ground-station component.  No I/O: a runtime feeds it and sends what it returns.

It keeps the fleet registry, the mission, the coordinator automaton (S13) and the
formation, and at each `step` turns them into one slot command per robot, the station
heartbeat and, when it changes, the group command (e-stop).

What the group does in each coordinator state:

* initial / stop: every robot is told ``pause`` and to hold where it is.
* reform: the formation is anchored at the leader's pose, facing the current goal; the
  followers are assigned to its slots by the auction and told ``transform`` towards them, moving
  as ``mission.reform_mode`` says (`fleetd.station.reform_motion`); when all report ``at_slot`` (and
  CAPT's lines are done) -> success_p.
* keep_formation: the leader is sent along the planned route to the current goal at a
  speed that drops while followers lag; followers are told ``movement`` towards their
  slots around the leader's reported pose (rigid, or along its trail:
  ``mission.formation_frame``).  With ``mission.formation_auto`` the shape is chosen from
  the room ahead (`fleetd.station.group_formation`); a change fires ``transformation`` (back to
  reform).  At the last goal, once every robot holds its slot -> success_m, the mission is done.
"""
from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from agents.geometry import Pose
from agents.wire.messages import (
    AutomatonInput,
    GroupCommand,
    LidarScan,
    Pose2D,
    RobotAutomatonState,
    RobotState,
    SlotCommand,
    StationHeartbeat,
)
from fleetd.config import StationConfig
from fleetd.coordinator import (
    TRANSITIONS,
    CoordinatorAutomaton,
    CoordinatorInput,
    CoordinatorState,
    Transition,
)
from fleetd.formation.shapes import shape
from fleetd.station.group_formation import GroupFormation
from fleetd.mapping.local_layer import LocalLayer
from fleetd.mapping.world_map import GoalRejected
from fleetd.station.mission import Mission, Point
from fleetd.station.reform_motion import ReformMotion
from fleetd.planning import PlanningError, make_planner
from fleetd.planning.planner import PlanInfo
from fleetd.planning.smoothing import in_sight
from fleetd.planning.trajectory import Trajectory, TrajectoryLimits, plan_trajectory
from fleetd.station.registry import FleetRegistry, RobotRecord

log = logging.getLogger(__name__)
CS = CoordinatorState


class CommandRefused(Exception):
    """A control-centre command the coordinator's state (or the mission) does not allow now."""

    def __init__(self, command: str, state: CoordinatorState, why: str):
        super().__init__(f"cannot {command}: {why} (coordinator state '{state.value}')")
        self.command = command
        self.state = state
        self.why = why


@dataclass
class StationOutput:
    commands: list[SlotCommand] = field(default_factory=list)
    heartbeat: StationHeartbeat | None = None
    group: GroupCommand | None = None


@dataclass(frozen=True)
class Slot:
    pose: Pose
    v_ref: float = 0.0
    omega_ref: float = 0.0
    speed_limit: float = 1.0


class Station:
    def __init__(self, cfg: StationConfig, stopwatch: Callable[[], float] | None = None):
        """``stopwatch`` (seconds, e.g. ``time.perf_counter``, passed in by the runtime) times each plan."""
        self.cfg = cfg
        self._stopwatch = stopwatch
        self.world = cfg.map.world_map()
        self.registry = FleetRegistry()
        self.coordinator = CoordinatorAutomaton()
        self.mission = Mission()
        pc = cfg.planning
        self.planner = make_planner(cfg.planner, res_m=pc.res_m, inflate_m=pc.inflate_m, landmarks=pc.landmarks)
        self.local_layer: LocalLayer | None = None
        if hasattr(self.planner, "warm_up"):
            self.planner.warm_up()
        if hasattr(self.planner, "grid"):
            g = self.planner.grid(self.world)
            self.local_layer = LocalLayer(g.blocked.shape, g.res_m, g.x0_m, g.y0_m, pc.inflate_m, pc.lidar_min_hits,
                                          pc.lidar_robot_clearance_m)
        self._layer_seen = 0          # the layer's version the route was last checked against
        self.replans: list[float] = []   # planning time (ms, or nan untimed) of each re-plan for the layer
        self.transitions: deque[Transition] = deque(maxlen=1000)
        self.route: list[Point] = []
        self.trajectory: Trajectory | None = None
        self._traj_tau = 0.0          # trajectory time reached (s), advanced slower when followers lag
        self._traj_at: float | None = None
        self.plan_info = PlanInfo(cfg.planner)
        self.group = GroupFormation(cfg.mission, cfg.planning, self.world)
        self._reform: ReformMotion | None = None   # how the followers move while re-forming
        self._chosen_at = -math.inf
        self.slot_errors: dict[str, float] = {}
        self.now = 0.0
        self._anchor: Pose | None = None
        self._seq = 0
        self._estop = False
        self._group_seq = 0
        self._group_due = True
        self._last_group_t = -math.inf
        self._last_heartbeat_t = -math.inf
        self._heartbeat_seq = 0

    # ---------------------------------------------------------------- control centre
    def set_goals(self, goals: list[Point], append: bool = False) -> None:
        """Replace (or extend) the goal queue; raises `GoalRejected` naming the first bad point."""
        for i, (x, y) in enumerate(goals):
            if not (math.isfinite(x) and math.isfinite(y)):
                raise GoalRejected(i, (x, y), "is not a finite point")
            self.world.check_goal(i, x, y, self.cfg.mission.goal_clearance_m)
            self._check_goal_in_layer(i, (x, y))
        self._check_reachable(goals, append)
        if append:
            self.mission.append_goals(goals)
        else:
            self.mission.set_goals(goals)
        self.route = []

    def on_scan(self, scan: LidarScan, now: float) -> None:
        """The leader's lidar: returns that are not the group go into the local layer (S7).  Dropped
        while a robot online has not reported where it is (its returns would become an obstacle)."""
        leader = self.registry.leader()
        if self.local_layer is None or leader is None or leader.state is None or scan.robot_id != leader.robot_id \
                or any(r.online and r.state is None for r in self.registry.robots.values()):
            return
        p = leader.state.pose
        robots = [(r.state.pose.x_m, r.state.pose.y_m) for r in self.registry.robots.values()
                  if r.state is not None and r.robot_id != leader.robot_id]
        self.local_layer.add_scan((p.x_m, p.y_m, p.yaw_rad), scan.angle_min_rad, scan.angle_increment_rad,
                                  np.asarray(scan.ranges_m), scan.range_max_m, robots)

    def on_drone_obstacles(self, polygons_m: list) -> None:
        """The drone map's obstacles (world metres), each time fleetd re-derives them: into the
        planning layer (replacing the previous set) unless ``planning.drone_obstacles`` is off."""
        if self.local_layer is not None and self.cfg.planning.drone_obstacles:
            self.local_layer.set_drone_obstacles(polygons_m)

    def _route_still_clear(self, start: Point) -> bool:
        """After the planning layer changed (lidar or drone map): is the remaining route still free?"""
        layer = self.local_layer
        if layer is None or layer.version == self._layer_seen or not self.route:
            return True
        self._layer_seen = layer.version
        return not self.planner.route_blocked(self.world, start, self.route, layer.core())

    def _check_goal_in_layer(self, index: int, goal: Point) -> None:
        """A goal on a cell that the drone map or the lidar blocked (inflated) is refused."""
        layer = self.local_layer
        if layer is None:
            return
        grid = self.planner.grid(self.world)
        r, c = grid.cell_of(*goal)
        if 0 <= r < layer.shape[0] and 0 <= c < layer.shape[1] and layer.overlay()[r, c]:
            raise GoalRejected(index, goal, f"is within {layer.inflate_m:g} m of an obstacle seen by "
                                            f"{' and '.join(layer.sources_near(r, c))}")

    def _seen(self) -> list[np.ndarray]:
        """The obstacle cells the lidar and the drone map added (not inflated)."""
        layer = self.local_layer
        return [layer.lidar_mask(), layer.drone.astype(bool)] if layer is not None else []

    def _overlay(self):
        """The cells the lidar and the drone map blocked, over the planning grid (None without a grid)."""
        return self.local_layer.overlay() if self.local_layer is not None else None

    def _check_reachable(self, goals: list[Point], append: bool) -> None:
        """With a grid planner: each goal must be reachable from the one before it (the first from
        the leader, or from the last queued goal when appending)."""
        if not hasattr(self.planner, "grid"):
            return
        leader = self.registry.leader()
        prev = self.mission.goals[-1] if append and self.mission.goals else \
            ((leader.state.pose.x_m, leader.state.pose.y_m) if leader is not None and leader.state is not None else None)
        for i, goal in enumerate(goals):
            if prev is not None:
                try:
                    self.planner.plan(self.world, prev, goal, self._overlay())
                except PlanningError as exc:
                    where = "the leader" if i == 0 and not append else f"({prev[0]:g}, {prev[1]:g})"
                    raise GoalRejected(i, goal, f"is unreachable from {where}: {getattr(exc, 'code', '')}: {exc}") \
                        from None
            prev = goal

    def start(self, now: float) -> None:
        if self.coordinator.state is not CS.INITIAL:
            raise CommandRefused("start", self.coordinator.state, "a mission is already under way; stop it first")
        if self.mission.remaining <= 0:
            raise CommandRefused("start", self.coordinator.state, "no goals queued; POST /api/v1/mission/goals first")
        if self.registry.leader() is None:
            raise CommandRefused("start", self.coordinator.state, "no leader robot is online")
        self._set_estop(False)
        self._fire(CoordinatorInput.MOVEMENT, now)

    def pause(self, now: float) -> None:
        self._fire_or_refuse("pause", CoordinatorInput.PAUSE_P, now)

    def resume(self, now: float) -> None:
        if self.coordinator.state is not CS.STOP:
            raise CommandRefused("resume", self.coordinator.state, "only a paused mission can resume")
        self._fire(CoordinatorInput.MOVEMENT, now)

    def stop(self, now: float) -> None:
        """Abort: every robot stops now (group e-stop) and the coordinator returns to initial."""
        self._set_estop(True)
        self._fire(CoordinatorInput.WAIT, now)

    def _fire_or_refuse(self, command: str, inp: CoordinatorInput, now: float) -> None:
        if not self.coordinator.allows(inp):
            raise CommandRefused(command, self.coordinator.state,
                                 f"'{inp.value}' is allowed only in " + ", ".join(
                                     sorted(s.value for s in CS if (s, inp) in TRANSITIONS)))
        self._fire(inp, now)

    def _fire(self, inp: CoordinatorInput, now: float) -> Transition:
        t = self.coordinator.fire(inp, now)
        self.transitions.append(t)
        log.info("coordinator %s --%s--> %s (robots: %s)", t.source.value, t.input.value, t.target.value, t.output.value)
        self._reform = None
        if t.source is CS.REFORM and t.target is CS.KEEP_FORMATION and self._anchor is not None:
            self.group.formed(self._anchor, len(self.registry.active()))
        if t.target is not CS.REFORM:
            self._anchor = None
        else:
            self.group.reset_assignment()   # re-assigned against the new anchor
        return t

    def _set_estop(self, on: bool) -> None:
        if on != self._estop:
            self._estop = on
            self._group_seq += 1
            self._group_due = True

    # ---------------------------------------------------------------- robots
    def on_robot_state(self, state: RobotState, now: float) -> None:
        self.registry.on_state(state, now)

    def on_presence(self, robot_id: str, online: bool, now: float) -> None:
        self.registry.set_presence(robot_id, online, now)
        log.info("robot %s %s", robot_id, "online" if online else "offline")

    # ---------------------------------------------------------------- the loop
    def step(self, now: float) -> StationOutput:
        self.now = now
        out = StationOutput()
        slots = self._slots(now)
        mode = AutomatonInput(self.coordinator.output.value)
        ttl = self.cfg.safety.command_ttl_s
        for rec in self.registry.active():
            slot = slots.get(rec.robot_id) or _hold(rec)
            self._seq += 1
            out.commands.append(SlotCommand(
                stamp_s=now, deadline_s=now + ttl, seq=self._seq, robot_id=rec.robot_id, mode=mode,
                target=Pose2D(x_m=slot.pose.x, y_m=slot.pose.y, yaw_rad=slot.pose.yaw),
                v_ref_mps=slot.v_ref, omega_ref_radps=slot.omega_ref, speed_limit_mps=slot.speed_limit))
        if now - self._last_heartbeat_t >= 1.0 / self.cfg.safety.heartbeat_hz - 1e-9:
            self._last_heartbeat_t = now
            self._heartbeat_seq += 1
            out.heartbeat = StationHeartbeat(stamp_s=now, station_id=self.cfg.station_id,
                                             coordinator_state=self.coordinator.state.value, seq=self._heartbeat_seq)
        if self._group_due or now - self._last_group_t >= 1.0:
            self._group_due = False
            self._last_group_t = now
            out.group = GroupCommand(stamp_s=now, seq=self._group_seq, estop=self._estop,
                                     reason="operator stop" if self._estop else "")
        return out

    def _slots(self, now: float) -> dict[str, Slot]:
        state = self.coordinator.state
        leader = self.registry.leader()
        if leader is None or state in (CS.INITIAL, CS.STOP):
            self.slot_errors = {}
            return {}
        if state is CS.REFORM:
            return self._reform_slots(leader, now)
        return self._formation_slots(leader, now)

    def _follower_offsets(self) -> list[tuple[RobotRecord, tuple[float, float]]]:
        """Each follower with its slot's offset in the leader's frame (the group's shape, filled by
        the auction around the re-forming anchor or the leader)."""
        followers = self.registry.followers()
        leader = self.registry.leader()
        base = self._anchor or (_pose(leader) if leader is not None else None)
        offs = self.group.offsets([(r.robot_id, (r.state.pose.x_m, r.state.pose.y_m)) for r in followers], base)
        return [(rec, offs[rec.robot_id]) for rec in followers]

    def follower_offsets(self) -> dict[str, tuple[float, float]]:
        """Each follower's slot offset (leader's frame, m) as the station holds it now."""
        return {rec.robot_id: off for rec, off in self._follower_offsets()}

    @property
    def formation(self) -> str:
        return self.group.name

    def set_formation(self, name: str, now: float, auto: bool = False) -> None:
        """Change the group's shape (S9); ``name = "auto"`` lets the station choose from the free
        width ahead, any other name turns that off.  Under way the group re-forms into the shape
        where the leader is (the coordinator's ``transformation``); in ``initial`` it waits for
        the next start; a stopped group is refused (resume first)."""
        state = self.coordinator.state
        if state is CS.STOP:
            raise CommandRefused("formation", state, "the group is stopped; resume it first")
        if name == "auto":
            self.group.auto = True
            self._chosen_at = -math.inf
            return
        shape(name)   # unknown names raise ValueError naming the known ones
        self.group.auto = auto
        if not self.group.set(name, now):
            return
        if state in (CS.KEEP_FORMATION, CS.REFORM):
            self._anchor = None
            self._fire(CoordinatorInput.TRANSFORMATION, now)

    def _reform_slots(self, leader: RobotRecord, now: float) -> dict[str, Slot]:
        lp = _pose(leader)
        if self._anchor is None:
            goal = self.mission.current
            yaw = math.atan2(goal[1] - lp.y, goal[0] - lp.x) if goal and lp.distance_to(*goal) > 0.5 else lp.yaw
            self._anchor = Pose(lp.x, lp.y, yaw)
            self.group.reset_assignment()   # assign the slots around this anchor
        anchor = self._anchor
        m = self.cfg.mission
        slots = {leader.robot_id: Slot(anchor, speed_limit=m.leader_speed_mps)}
        followers = self._follower_offsets()
        here = {rec.robot_id: (rec.state.pose.x_m, rec.state.pose.y_m) for rec, _ in followers}
        goals = {rec.robot_id: anchor.compose(dx, dy) for rec, (dx, dy) in followers}
        if self._reform is None or set(self._reform.ids) != set(goals):
            self._reform = ReformMotion(m.reform_mode, here, goals, now, m.follower_speed_mps * REFORM_SPEED_SHARE,
                                        m.reform_safety_m, m.robot_radius_m, self.group.clearance(self._seen()),
                                        m.robot_radius_m + m.formation_margin_m)
        for rid, t in self._reform.targets(now, here).items():
            rec = self.registry.robots[rid]
            yaw = rec.state.pose.yaw_rad if t.hold else anchor.yaw if t.yaw is None else t.yaw
            slots[rid] = Slot(Pose(t.x, t.y, yaw), t.v_ref, 0.0, m.follower_speed_mps)
        self._record_errors(slots)
        robots = self.registry.active()
        if self._reform.finished(now) and \
                all(r.state.automaton is RobotAutomatonState.REFORMING and r.state.at_slot for r in robots):
            self._fire(CoordinatorInput.SUCCESS_P, now)
        return slots

    def _formation_slots(self, leader: RobotRecord, now: float) -> dict[str, Slot]:
        m = self.cfg.mission
        lp = _pose(leader)
        goal = self.mission.current
        if goal is not None and lp.distance_to(*goal) <= m.goal_tolerance_m and not self.mission.on_last_goal:
            self.mission.advance(now)
            log.info("goal %d reached at t=%.1f s", self.mission.index, now)
            self.route = []
            goal = self.mission.current
        if goal is None:   # goals replaced by an empty list mid-mission: hold here
            goal = (lp.x, lp.y)
        replan = bool(self.route) and self.route[-1] == goal and not self._route_still_clear((lp.x, lp.y))
        if not self.route or self.route[-1] != goal or replan:
            if replan:
                log.info("route to (%.1f, %.1f) blocked by what the lidar sees: re-planning", *goal)
            if not self._plan((lp.x, lp.y), goal, now, replan):
                return {**{rec.robot_id: _hold(rec) for rec, _ in self._follower_offsets()}, leader.robot_id: _hold(leader)}
        waypoint = self.route[0]
        if len(self.route) > 1 and lp.distance_to(*waypoint) <= m.goal_tolerance_m:
            self.route.pop(0)
            waypoint = self.route[0]
        self.group.remember(lp)
        if self.group.auto and now - self._chosen_at >= CHOOSE_PERIOD_S:
            self._chosen_at = now
            pick = self.group.choose(lp, self.route, len(self.registry.active()), self._seen())
            if pick != self.formation:
                log.info("free width %.1f m: re-forming from %s into %s", self.group.free_width_m, self.formation, pick)
                self.set_formation(pick, now, auto=True)
                return self._reform_slots(leader, now)

        followers = self._follower_offsets()
        placed = self.group.place(lp, leader.state.v_mps, leader.state.omega_radps,
                                  {rec.robot_id: off for rec, off in followers})
        slots = {rid: Slot(pose, v, w, m.follower_speed_mps) for rid, (pose, v, w) in placed.items()}
        self._record_errors(slots)
        lag = max(self.slot_errors.values(), default=0.0)
        factor = min(1.0, max(0.0, (m.lag_stop_m - lag) / (m.lag_stop_m - m.lag_slowdown_m))) \
            if m.lag_stop_m > m.lag_slowdown_m else float(lag < m.lag_stop_m)
        at_goal = self.mission.on_last_goal and lp.distance_to(*goal) <= m.goal_tolerance_m
        if at_goal:   # arrived: hold here, facing as now (the bearing to a point this close is noise)
            slots[leader.robot_id] = _hold(leader)
        elif self.trajectory is not None:
            slots[leader.robot_id] = self._trajectory_slot(factor, now)
        else:
            yaw = math.atan2(waypoint[1] - lp.y, waypoint[0] - lp.x)
            slots[leader.robot_id] = Slot(Pose(waypoint[0], waypoint[1], yaw), speed_limit=m.leader_speed_mps * factor)

        settled = all(r.state.at_slot and r.state.automaton is RobotAutomatonState.FORMATION for r, _ in followers)
        if at_goal and settled and abs(leader.state.v_mps) < 0.05:
            self.mission.advance(now)
            self._fire(CoordinatorInput.SUCCESS_M, now)
        return slots

    def _plan(self, start: Point, goal: Point, now: float, replan: bool = False) -> bool:
        """Plan the route to ``goal``; on failure hold the group and retry after ``PLAN_RETRY_S``."""
        info = self.plan_info
        if info.error is not None and info.goal == goal and now - info.stamp_s < PLAN_RETRY_S:
            return False
        overlay = self._overlay()
        if self.local_layer is not None:
            self._layer_seen = self.local_layer.version
        t0 = self._stopwatch() if self._stopwatch else None
        try:
            route = self.planner.plan(self.world, start, goal, overlay)
            error = None
        except PlanningError as exc:
            route, error = [], f"{getattr(exc, 'code', 'planning_error')}: {exc}"
            if error != info.error:
                log.warning("no route to (%.2f, %.2f): %s", goal[0], goal[1], error)
        ms = None if t0 is None else (self._stopwatch() - t0) * 1000.0
        if replan:
            self.replans.append(float("nan") if ms is None else ms)
        self.plan_info = PlanInfo(self.planner.name, now, goal, error, ms, info.count + 1,
                                  getattr(self.planner, "last_expansions", None))
        self.route = list(route)
        self.trajectory = None
        if error is None and self.cfg.mission.leader_reference == "trajectory" and route:
            self._start_trajectory(start, route)
        return error is None

    def _start_trajectory(self, start: Point, route: list[Point]) -> None:
        m = self.cfg.mission
        leader = self.registry.leader()
        yaw = leader.state.pose.yaw_rad if leader is not None and leader.state is not None else None
        v0 = max(0.0, leader.state.v_mps) if leader is not None and leader.state is not None else 0.0
        lim = TrajectoryLimits(m.leader_speed_mps, m.leader_turn_rate_radps, m.leader_accel_mps2)
        clear = None
        if hasattr(self.planner, "grid"):
            grid = self.planner.grid(self.world)
            clear = lambda a, b: in_sight(grid.blocked, grid.cell_of(*a), grid.cell_of(*b))  # noqa: E731
        try:
            self.trajectory = plan_trajectory([start] + list(route), lim, clear=clear, initial_yaw=yaw,
                                              v_start=v0 if v0 > 0.05 else 0.0)
        except ValueError:   # start and goal the same point
            self.trajectory = None
        self._traj_tau, self._traj_at = 0.0, None

    def _trajectory_slot(self, factor: float, now: float) -> Slot:
        """The leader's moving reference; the trajectory's clock runs at ``factor`` (followers lagging)."""
        if self._traj_at is not None:
            self._traj_tau += max(0.0, now - self._traj_at) * factor
        self._traj_at = now
        x, y, yaw, v, w = self.trajectory.at(self._traj_tau)
        return Slot(Pose(x, y, yaw), v * factor, w * factor, self.cfg.mission.leader_speed_mps)

    def _record_errors(self, slots: dict[str, Slot]) -> None:
        errors = {}
        for rec in self.registry.followers():
            slot = slots.get(rec.robot_id)
            if slot is not None:
                errors[rec.robot_id] = _pose(rec).distance_to(slot.pose.x, slot.pose.y)
        self.slot_errors = errors


PLAN_RETRY_S = 1.0
CHOOSE_PERIOD_S = 0.5   # how often the automatic formation choice looks at the room ahead
REFORM_SPEED_SHARE = 0.6   # CAPT's lines are timed for this share of the followers' top speed (they must also turn)


def _pose(rec: RobotRecord) -> Pose:
    p = rec.state.pose
    return Pose(p.x_m, p.y_m, p.yaw_rad)


def _hold(rec: RobotRecord) -> Slot:
    return Slot(_pose(rec), speed_limit=0.0)
