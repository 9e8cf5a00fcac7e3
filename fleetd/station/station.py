"""`Station`: the ground-station component.  No I/O: a runtime feeds it and sends what it returns.

It routes each input to the concern it belongs to and, at each `step`, collects one slot
command per robot, the station heartbeat and, when due, the group command:

* `Fleet` (robot states, presence), `Mission` (the goal queue), `LeaderRoute` (the leader's
  route: planning, re-planning, the trajectory; the lidar's and the drone map's obstacles),
  `LeaderSlam` (S4: the leader's lidar SLAM, its pose for the planning layer and for the agent),
  `Group` (shape, assignment, re-forming motion, slot errors), `Coordination` (the S13
  automaton), `Safety` (e-stop, heartbeat, command deadlines and sequence numbers);
* every decision and refusal goes to one `EventLog` (``events``).

What the group does in each coordinator state:

* initial / stop: every robot is told ``pause`` and to hold where it is.
* reform: the formation is anchored at the leader's pose, facing the current goal; the
  followers are assigned to its slots and told ``transform`` towards them, moving as
  ``mission.reform_mode`` says; when all report themselves at their final slots (and CAPT's
  lines are done), or none has come nearer for ``mission.reform_stall_s`` -> success_p.
* keep_formation: the leader is sent along its route to the current goal at a speed that
  drops while followers lag; followers are told ``movement`` towards their slots around the
  leader (rigid, or along its trail), each moved, when it must be, to a place clear of the
  obstacles the station knows and in its follower's sight (``mission.slot_clearance_m``: a slot
  in or behind a rock would stall the follower, and the leader waiting for it).  With
  ``mission.formation_auto`` the shape is chosen from the room ahead; a change fires ``transformation`` (back to reform),
  and so does a goal reached where the way to the next turns by more than ``mission.reform_turn_deg``.  At the last
  goal, once every robot holds its slot -> success_m, the mission is done.
"""
from __future__ import annotations

import base64
import math
import zlib
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from agents.geometry import Pose
from agents.wire.agent_info import AgentInfo
from agents.wire.messages import (
    CameraFix, GroupCommand, RejoinRequest, HaltReason, LidarScan, RobotAutomatonState, RobotRole, RobotState,
    SlamFix, SlotCommand, StationHeartbeat,
)
from fleetd.config import StationConfig
from fleetd.coordinator import CoordinatorInput, CoordinatorState
from fleetd.mapping.map_tie import TieOutcome
from fleetd.mapping.world_map import GoalRejected
from fleetd.slam.graph_slam import MapSnapshot
from fleetd.station.coordination import CommandRefused, Coordination
from fleetd.station.events import CollisionReported, EventLog, GoalRefused, GroupHeld, LeaderHandedOver, LeaderLost, MapTied, MissionRestored, MapTieRefused, MapUpdated, OperatorCommand, ReformStalled, TurnReform, goals_text
from fleetd.station.robot_faults import Bench
from fleetd.station.robot_versions import AgentBuilds
from fleetd.station.fleet import Fleet, RobotRecord
from fleetd.station.group import Group, Slot, hold, pose_of
from fleetd.station.leader_slam import LeaderSlam
from fleetd.station.mission import Mission, Point
from fleetd.station.route import LeaderRoute
from fleetd.station.safety import Safety

CS, CI = CoordinatorState, CoordinatorInput
MAX_GOALS = 1000         # goals a mission holds, reached ones included (a request's list is bounded too)
RELEASE_GRACE_S = 2.0    # s after a release by which every agent has heard it (sent, then repeated each second)
__all__ = ["CommandRefused", "Station", "StationOutput"]


def _std_m(rec: RobotRecord) -> float:
    """1-sigma of a robot's reported position (m), the larger axis; 0 before it reported."""
    return math.sqrt(max(rec.state.var_x_m2, rec.state.var_y_m2)) if rec.state is not None else 0.0


@dataclass
class StationOutput:
    commands: list[SlotCommand] = field(default_factory=list)
    heartbeat: StationHeartbeat | None = None
    group: GroupCommand | None = None
    rejoins: list[RejoinRequest] = field(default_factory=list)


class Station:
    def __init__(self, cfg: StationConfig, stopwatch: Callable[[], float] | None = None, epoch: int = 0,
                 version: str = "unknown", background_tables: Callable | None = None):
        """``stopwatch`` (seconds, e.g. ``time.perf_counter``, passed in by the runtime) times each plan;
        ``epoch``: this session's, chosen by the runtime at start (`Safety`); ``version``: the
        station's build, which the robots' builds are compared with (`AgentBuilds`);
        ``background_tables``: a runner building the planner's tables beside the loop (`LeaderRoute`)."""
        self.cfg = cfg
        self.world = cfg.map.world_map()
        self.events = EventLog()
        self.fleet = Fleet(self.events, cfg.fleet.members(), cfg.fleet.forget_after_s)
        self.mission = Mission(self.events)
        self.route = LeaderRoute(cfg, self.world, self.events, stopwatch, background_tables)
        self.group = Group(cfg.mission, cfg.planning, self.world, self.events)
        self.coordinator = Coordination(self.events)
        self.safety = Safety(cfg.safety, cfg.station_id, self.events, epoch)
        slam = cfg.slam.params()
        self.slam = LeaderSlam(slam) if slam.enabled else None
        # who may take the lead if the leader is lost: the config's robots with a lidar
        self._lidar_ids = cfg.fleet.with_lidar()
        self._drone_obstacles: list[np.ndarray] = []    # the drone map's last obstacles (kept for a restart)
        self.bench = Bench(self.fleet, self.events)     # robots out for a driver fault, and the rejoin
        self.builds = AgentBuilds(self.fleet, self.events, version)   # which version each board runs
        self.now = 0.0

    # ---------------------------------------------------------------- control centre
    def _operator(self, command: str, now: float, action: Callable[[], str]) -> None:
        """Run an operator's command and record it with its result (what it did, or why not)."""
        try:
            detail = action()
        except (CommandRefused, GoalRejected, ValueError) as exc:
            self.events.record(OperatorCommand(command, False, str(exc), self.coordinator.state.value), now)
            raise
        self.events.record(OperatorCommand(command, True, detail, self.coordinator.state.value), now)

    def set_goals(self, goals: list[Point], append: bool = False, now: float | None = None) -> tuple[Point, ...]:
        """Replace (or extend) the goal queue; raises `GoalRejected` naming the first bad point.  Returns
        the unreached goals replaced."""
        now = self.now if now is None else now
        replaced: list[tuple[Point, ...]] = []

        def act() -> str:
            leader = self.fleet.leader()
            start = self.mission.goals[-1] if append and self.mission.goals else leader.xy if leader else None
            try:
                held = len(self.mission.goals) if append else 0
                if held + len(goals) > MAX_GOALS:
                    k = max(0, MAX_GOALS - held)
                    raise GoalRejected(k, goals[min(k, len(goals) - 1)],
                                       f"is one too many: a mission holds at most {MAX_GOALS} goals ({held} held)")
                self.route.check_goals(goals, start, append)
            except GoalRejected as exc:
                self.events.record(GoalRefused(exc.index, exc.point, exc.why), now)
                raise
            replaced.append(self.mission.set_goals(goals, now, append))
            self.route.clear()
            return goals_text(len(goals), append, len(replaced[0]))

        self._operator("goals", now, act)
        return replaced[0]

    def start(self, now: float) -> None:
        def act() -> str:
            state = self.coordinator.state
            if state is not CS.INITIAL:
                raise CommandRefused("start", state, "a mission is already under way; stop it first")
            if self.mission.remaining <= 0:
                raise CommandRefused("start", state, "no goals queued; POST /api/v1/mission/goals first")
            if self.fleet.leader() is None:
                out = next((r for r in self.fleet.benched() if r.role is RobotRole.LEADER), None)
                raise CommandRefused("start", state, f"the leader {out.robot_id} is out of the group: {out.benched}"
                                     if out is not None else "no leader robot is online")
            self.safety.set_estop(False, now, "mission started")
            self.safety.release(now)
            self._fire(CI.MOVEMENT, now)
            return f"{self.mission.remaining} goal(s) to go"
        self._operator("start", now, act)

    def pause(self, now: float) -> None:
        def act() -> str:
            self.coordinator.require("pause", CI.PAUSE_P)
            self._fire(CI.PAUSE_P, now)
            return "every robot holds"
        self._operator("pause", now, act)

    def resume(self, now: float) -> None:
        def act() -> str:
            if self.coordinator.state is not CS.STOP:
                raise CommandRefused("resume", self.coordinator.state, "only a paused mission can resume")
            self.safety.release(now)
            self._fire(CI.MOVEMENT, now)
            return "re-forming, then on"
        self._operator("resume", now, act)

    def rejoin(self, robot_id: str, now: float) -> None:
        """The operator asks a robot out for a driver fault back (`Bench.ask_back`)."""
        self._operator(f"rejoin {robot_id}", now,
                       lambda: self.bench.ask_back(robot_id, now, self.safety.epoch, self.coordinator.state))

    def stop(self, now: float) -> None:
        """Abort: every robot stops now (group e-stop) and the coordinator returns to initial."""
        def act() -> str:
            self.safety.set_estop(True, now, "operator stop")
            self._fire(CI.WAIT, now)
            return "group e-stop"
        self._operator("stop", now, act)

    @property
    def formation(self) -> str:
        return self.group.shape

    def set_formation(self, name: str, now: float) -> None:
        """The operator's choice of shape (S9); ``name = "auto"`` lets the station choose from the room
        ahead, any other name turns that off.  Under way the group re-forms into the shape where the
        leader is (the coordinator's ``transformation``); in ``initial`` it waits for the next start;
        a stopped group is refused (resume first)."""
        def act() -> str:
            state = self.coordinator.state
            if state is CS.STOP:
                raise CommandRefused("formation", state, "the group is stopped; resume it first")
            if name == "auto":
                self.group.set_auto()
                return "the station chooses the shape"
            return f"{name}" if self._take_shape(name, now, "operator") else f"already {name}"
        self._operator("formation", now, act)

    def _take_shape(self, name: str, now: float, by: str) -> bool:
        if not self.group.set_shape(name, now, by):
            return False
        if self.coordinator.state in (CS.KEEP_FORMATION, CS.REFORM):
            self._fire(CI.TRANSFORMATION, now)
        return True

    def _fire(self, inp: CoordinatorInput, now: float) -> None:
        t = self.coordinator.fire(inp, now)
        if t.source is CS.REFORM and t.target is CS.KEEP_FORMATION:
            self.group.formed(len(self.fleet.active()))
        if t.target is CS.REFORM:
            self.group.enter_reform()
        else:
            self.group.leave_reform()

    # ---------------------------------------------------------------- robots, lidar, drone map
    def on_robot_state(self, state: RobotState, now: float) -> None:
        self.fleet.on_state(state, now)

    def on_presence(self, robot_id: str, online: bool, now: float) -> None:
        self.fleet.on_presence(robot_id, online, now)

    def on_agent_info(self, info: AgentInfo, now: float) -> None:
        """An agent's build (`AgentBuilds`: another version warns, another wire schema is refused)."""
        self.builds.on_info(info, now)

    def on_collision(self, a: str, b: str, what: str, now: float) -> None:
        """A contact the simulator reported (robots ``a`` and ``b``, or a robot and an obstacle): logged."""
        self.events.record(CollisionReported(a, b, what), now)

    def on_scan(self, scan: LidarScan, now: float) -> SlamFix | None:
        """The leader's lidar: the SLAM (S4) corrects the pose it was taken at, and returns that are not
        the group go into the planning layer (S7) at that pose.  Returns the SLAM fix for the leader's
        agent, if any.  A follower's scan goes into the planning layer at its own pose.  Dropped while a
        robot online has not reported where it is (its returns would become an obstacle)."""
        leader = self.fleet.leader()
        if leader is None or not self.fleet.all_reported():
            return None
        if scan.robot_id != leader.robot_id:
            self._follower_scan(scan)
            return None
        believed = pose_of(leader) if scan.pose is None else Pose(scan.pose.x_m, scan.pose.y_m, scan.pose.yaw_rad)
        std = _std_m(leader)
        robots, _ = self._group_seen_by(leader.robot_id, std)     # the leader's scans: the plain clearance
        fix = None
        if self.slam is not None:
            step = self.slam.on_scan(scan, (believed.x, believed.y, believed.yaw), robots, std)
            fix = step.fix
            if step.std_m < std:      # over open ground the SLAM only dead-reckons: the GPS-fused pose is surer
                believed = Pose(*step.pose)
        self.route.add_scan(believed, scan.angle_min_rad, scan.angle_increment_rad, np.asarray(scan.ranges_m),
                            scan.range_max_m, robots)
        return fix

    def _follower_scan(self, scan: LidarScan) -> None:
        """A follower's scan into the planning layer at the pose it was taken at (``planning.follower_scans``)."""
        rec = self.fleet.robots.get(scan.robot_id)
        if not self.cfg.planning.follower_scans or rec is None or rec.state is None:
            return
        pose = pose_of(rec) if scan.pose is None else Pose(scan.pose.x_m, scan.pose.y_m, scan.pose.yaw_rad)
        robots, margins = self._group_seen_by(scan.robot_id, _std_m(rec))
        self.route.add_scan(pose, scan.angle_min_rad, scan.angle_increment_rad, np.asarray(scan.ranges_m),
                            scan.range_max_m, robots, margins)

    def _group_seen_by(self, scanner_id: str, scanner_std_m: float) -> tuple[list[Point], list[float]]:
        """The other robots' reported positions, and how much farther than the layer's clearance a
        return off each may land: 2 sigma of its position and the scanner's together (a leader on a
        poor GPS is not where a follower's scan expects it, and must not become an obstacle).  The
        leader's own scans keep the plain clearance: with the margins, returns off the walls of
        reform_gap's gap were skipped as the group passed, and the shapes flipped (e2e)."""
        others = [r for r in self.fleet.robots.values() if r.state is not None and r.robot_id != scanner_id]
        return [r.xy for r in others], [2.0 * math.hypot(_std_m(r), scanner_std_m) for r in others]

    def on_drone_obstacles(self, polygons_m: list) -> None:
        """The drone map's obstacles (world metres), each time fleetd re-derives them: into the planning
        layer (replacing the previous set) unless ``planning.drone_obstacles`` is off."""
        self._drone_obstacles = [np.asarray(p, float) for p in polygons_m]
        self.route.set_drone_obstacles(polygons_m)

    def on_map_layers(self, obstacles_m: list, version: int, frames_used: int, now: float) -> None:
        """The drone map re-derived its layers: its obstacles go into the planning layer, and it is logged."""
        self.on_drone_obstacles(obstacles_m)
        self.events.record(MapUpdated(version, len(obstacles_m), frames_used), now)

    def slam_map(self, keyframes: int) -> MapSnapshot | None:
        """The leader's recent SLAM keyframes (S4, world frame), to tie the drone map to (S5); None without."""
        return None if self.slam is None else self.slam.local_map(keyframes)

    def on_map_tie(self, outcome: TieOutcome, now: float) -> None:
        """What became of an attempt to tie the drone map to the SLAM map: logged."""
        t = outcome.tie
        if outcome.tied:
            self.events.record(MapTied(round(outcome.confidence, 3), outcome.pairs, round(outcome.correction_m, 3),
                                       round(math.degrees(t.theta_rad), 3), round(t.scale, 4), round(t.tx_m, 3),
                                       round(t.ty_m, 3)), now)
        else:
            self.events.record(MapTieRefused(outcome.reason), now)

    def camera_fixes(self, placement, drone_id: str) -> list[CameraFix]:
        """The camera fix (S11) of each robot a placed frame saw, by the marker its agent announced."""
        by_marker = {r.state.marker_id: r.robot_id for r in self.fleet.robots.values()
                     if r.state is not None and r.state.marker_id is not None}
        return [CameraFix(stamp_s=placement.stamp_s, robot_id=by_marker[fx.marker_id], marker_id=fx.marker_id,
                          drone_id=drone_id, frame_seq=placement.seq, x_m=fx.x_m, y_m=fx.y_m,
                          std_m=max(fx.std_m, 1e-3), yaw_rad=fx.yaw_rad, yaw_std_rad=max(fx.yaw_std_rad, 1e-4))
                for fx in placement.fixes if fx.marker_id in by_marker]   # a marker no robot announced: none

    def follower_offsets(self) -> dict[str, tuple[float, float]]:
        """Each follower's slot offset (leader's frame, m) as the station holds it now."""
        return self.group.offsets(self.fleet.leader(), self.fleet.followers(), self.now)

    # ---------------------------------------------------------------- the loop
    def step(self, now: float) -> StationOutput:
        self.now = now
        self.fleet.expire(now)
        self._review_benched(now)
        self._hold_if_released_lost(now)
        self._keep_a_leader(now)
        slots = self._slots(now)
        ordered = {rec.robot_id: slots.get(rec.robot_id) or hold(rec) for rec in self.fleet.active()}
        return StationOutput(self.safety.slot_commands(now, ordered, self.coordinator.robot_input),
                             self.safety.heartbeat(now, self.coordinator.state.value),
                             self.safety.group_command(now), self.bench.take_requests())

    # ---------------------------------------------------------------- surviving a restart
    def snapshot(self) -> dict:
        """What a restarted station needs to carry on (plain data, for the runtime's store): the goals
        and progress, the shape, the coordinator's state, the drone map's obstacles and the lidar's
        local map (its log-odds, zlib-compressed)."""
        m = self.mission
        snap = {"goals": [list(g) for g in m.goals], "index": m.index, "reached": list(m.reached),
                "formation": self.group.shape, "auto": self.group.auto, "state": self.coordinator.state.value,
                "drone_obstacles": [[list(v) for v in poly] for poly in self._drone_obstacles]}
        layer = self.route.layer
        if layer is not None and layer.lidar.l.any():    # the lidar's local map, compressed
            snap["local_map"] = {"shape": list(layer.lidar.l.shape),
                                 "log_odds": base64.b64encode(zlib.compress(layer.lidar.l.tobytes(), 6)).decode()}
        return snap

    def restore(self, snap: dict, now: float) -> None:
        """Carry on from ``snapshot()``: a mission that was under way (or paused) is held in ``stop``,
        for the operator to resume; one that had not started or had finished comes back in ``initial``."""
        goals = [tuple(g) for g in snap.get("goals", [])][:MAX_GOALS]
        if goals:
            self.mission.goals, self.mission.index = goals, min(int(snap.get("index", 0)), len(goals))
            self.mission.reached = [float(t) for t in snap.get("reached", [])][:len(goals)]
        if snap.get("formation"):
            try:
                self.group.set_shape(snap["formation"], now, "auto" if snap.get("auto") else "restored")
            except ValueError:
                pass                                          # a shape this version does not know
        if snap.get("auto"):
            self.group.set_auto()
        polygons = snap.get("drone_obstacles") or []
        if polygons:
            self.on_drone_obstacles(polygons)
        local = snap.get("local_map")
        if local and self.route.layer is not None:
            try:
                grid = np.frombuffer(zlib.decompress(base64.b64decode(local["log_odds"])), np.float32)
                self.route.layer.restore_lidar(grid.reshape(local["shape"]))
            except (ValueError, KeyError, TypeError, zlib.error):
                pass                                          # another grid, or damaged: built again
        was = snap.get("state", CS.INITIAL.value)
        if was in (CS.REFORM.value, CS.KEEP_FORMATION.value, CS.STOP.value) and self.mission.remaining > 0:
            self.coordinator.restore(CS.STOP, now)
            self.events.record(MissionRestored(len(goals), self.mission.index, was), now)

    def on_planning_tables(self, now: float) -> None:
        """The planner's tables built beside the loop are used from now on (`route.tables_built()`)."""
        self.route.adopt_tables(now)

    def on_clock_reset(self, now: float) -> None:
        """The simulator restarted: the clock is back at ``now``.  The heartbeat and the group command
        go out again at once, the last release is forgotten (the agents hold, the mission under way
        pauses, the operator resumes), and the re-form and the route start again from where the
        robots now are."""
        self.safety.on_clock_reset()
        self.route.clear()
        if self.coordinator.state is CS.REFORM:
            self.group.enter_reform()

    def _review_benched(self, now: float) -> None:
        """Robots back from a fault (`Bench.review`); a mission under way re-forms round the robots
        it has now (n - 1, or n again), keeping clear of those standing outside it (a faulted
        leader: `_keep_a_leader` hands over)."""
        changed = self.bench.review(now, self.coordinator.state)
        leader = self.fleet.leader()
        if (changed and self.coordinator.state in (CS.REFORM, CS.KEEP_FORMATION) and leader is not None
                and changed - {leader.robot_id}):
            self._fire(CI.TRANSFORMATION, now)

    def _keep_a_leader(self, now: float) -> None:
        """The leader lost under way: the robot online with a lidar nearest where it was takes the
        lead (its SLAM starts a new map) and the group re-forms round it; with none, the group
        holds (the mission pauses) and the event log says why."""
        if self.coordinator.state not in (CS.REFORM, CS.KEEP_FORMATION) or self.fleet.leader() is not None:
            return
        lost = next((r for r in self.fleet.robots.values() if r.role is RobotRole.LEADER), None)
        if lost is None or (lost.online and lost.benched is None):
            return                                       # no leader known, or it has not reported yet
        where = lost.xy if lost.state is not None else None
        able = [r for r in self.fleet.active() if r.robot_id in self._lidar_ids]
        if not able:
            self._fire(CI.PAUSE_P, now)
            self.events.record(LeaderLost(lost.robot_id, "no robot online has a lidar to lead with "
                                                         "(fleet.robots[].lidar)"), now)
            return
        new = min(able, key=lambda r: (math.dist(r.xy, where) if where else 0.0, r.robot_id))
        self.fleet.hand_over(new.robot_id)
        if self.slam is not None:
            self.slam = LeaderSlam(self.cfg.slam.params())
        self.route.clear()
        self.events.record(LeaderHandedOver(lost.robot_id, new.robot_id), now)
        self._fire(CI.TRANSFORMATION, now)

    def _hold_if_released_lost(self, now: float) -> None:
        """Robots that lost the station for long hold until the operator's release: a mission under
        way pauses, so that the operator's resume is what sets the group going again."""
        if self.coordinator.state not in (CS.REFORM, CS.KEEP_FORMATION):
            return
        # a report made before the release (or its repeat) reached the robot does not count
        heard_by = self.safety.released_at_s + RELEASE_GRACE_S
        held = tuple(r.robot_id for r in self.fleet.active()
                     if r.state.halt is HaltReason.AWAIT_RELEASE and r.state.stamp_s > heard_by)
        if held:
            self._fire(CI.PAUSE_P, now)
            self.events.record(GroupHeld(held), now)

    def _slots(self, now: float) -> dict[str, Slot]:
        state = self.coordinator.state
        leader = self.fleet.leader()
        if leader is None or state in (CS.INITIAL, CS.STOP):
            self.group.clear_errors()
            return {}
        if state is CS.REFORM:
            return self._reform(leader, now)
        return self._keep_formation(leader, now)

    def _reform(self, leader: RobotRecord, now: float) -> dict[str, Slot]:
        slots = self.group.reform_slots(leader, self.fleet.followers(), self.mission.current, now, self.route.seen(),
                                        self.fleet.parked())
        done, short = self.group.reform_done(self.fleet.followers(), now)
        if done and all(r.state.automaton is RobotAutomatonState.REFORMING and (r.state.at_slot or r.robot_id in short)
                        for r in self.fleet.active()):
            if short:
                self.events.record(ReformStalled(short, self.cfg.mission.reform_stall_s), now)
            self._fire(CI.SUCCESS_P, now)
        return slots

    def _keep_formation(self, leader: RobotRecord, now: float) -> dict[str, Slot]:
        m = self.cfg.mission
        lp = pose_of(leader)
        goal = self.mission.current
        if goal is not None and lp.distance_to(*goal) <= m.goal_tolerance_m and not self.mission.on_last_goal:
            self.mission.advance(now)
            self.route.clear()
            goal = self.mission.current
            turn = math.degrees(math.remainder(math.atan2(goal[1] - lp.y, goal[0] - lp.x) - lp.yaw, math.tau))
            if abs(turn) > m.reform_turn_deg and lp.distance_to(*goal) > m.goal_tolerance_m:
                self.events.record(TurnReform(self.mission.index, goal, round(turn, 1)), now)
                self._fire(CI.TRANSFORMATION, now)
                return self._reform(leader, now)
        if goal is None:   # goals replaced by an empty list mid-mission: hold here
            goal = (lp.x, lp.y)
        followers = self.fleet.followers()
        if not self.route.ensure(lp, leader.state.v_mps, goal, now):
            self.group.offsets(leader, followers, now)
            return {**{rec.robot_id: hold(rec) for rec in followers}, leader.robot_id: hold(leader)}
        waypoint = self.route.next_waypoint(lp)
        self.group.formation.remember(lp)
        if self.group.due_choice(now):
            pick = self.group.formation.choose(lp, self.route.waypoints, len(self.fleet.active()), self.route.seen())
            if pick != self.group.shape:
                self._take_shape(pick, now, "auto")
                return self._reform(leader, now)

        slots = self.group.formation_slots(leader, followers, now, self.route.reachable_slot, self.fleet.parked())
        factor = self.group.leader_speed_factor()
        at_goal = self.mission.on_last_goal and lp.distance_to(*goal) <= m.goal_tolerance_m
        if at_goal:   # arrived: hold here, facing as now (the bearing to a point this close is noise)
            slots[leader.robot_id] = hold(leader)
        elif self.route.trajectory is not None:
            pose, v, w = self.route.reference(factor, now, lp)
            slots[leader.robot_id] = Slot(pose, v, w, m.leader_speed_mps)
        else:
            yaw = math.atan2(waypoint[1] - lp.y, waypoint[0] - lp.x)
            slots[leader.robot_id] = Slot(Pose(waypoint[0], waypoint[1], yaw), speed_limit=m.leader_speed_mps * factor)

        settled = all(r.state.at_slot and r.state.automaton is RobotAutomatonState.FORMATION for r in followers)
        if at_goal and settled and abs(leader.state.v_mps) < 0.05:
            self.mission.advance(now)
            self._fire(CI.SUCCESS_M, now)
        return slots
