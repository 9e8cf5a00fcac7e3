"""`LeaderRoute`: the leader's way to the current goal: planning, re-planning and its moving reference.

It holds the global planner (`fleetd.planning`, chosen by ``planner`` in the config), the
planning layer of what the leader's lidar and the drone map saw (`LocalLayer`), the route's
waypoints, and, with ``mission.leader_reference = "trajectory"``, the time-parameterised
trajectory along them and how far its clock has run.  A route is planned for a new goal, re-
planned when the layer changes under it (S7), and retried ``PLAN_RETRY_S`` after a failure;
each plan and each failure is recorded with its reason.  Goals are checked here before they
are queued: finite, inside the map and clear of its obstacles, clear of what the layer saw,
and reachable one from the next.

World ENU metres and seconds; planning times (ms) come from the runtime's stopwatch.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Callable

import cv2
import numpy as np

from agents.geometry import Pose
from fleetd.config import StationConfig
from fleetd.formation.slot_clearance import reachable_place
from fleetd.mapping.local_layer import LocalLayer
from fleetd.mapping.occupancy import rasterise
from fleetd.mapping.world_map import GoalRejected, WorldMap
from fleetd.planning import PlanningError, make_planner
from fleetd.planning.planner import PlanInfo
from fleetd.planning.smoothing import in_sight
from fleetd.planning.trajectory import Trajectory, TrajectoryLimits, plan_trajectory
from fleetd.station.events import EventLog, PlanFailed, PlanningTablesReady, RoutePlanned
from fleetd.station.speed_governor import lag_factor

Point = tuple[float, float]
PLAN_RETRY_S = 1.0


class LeaderRoute:
    def __init__(self, cfg: StationConfig, world: WorldMap, events: EventLog,
                 stopwatch: Callable[[], float] | None = None, background_tables: Callable | None = None):
        """``background_tables``: a runner (`fleetd.runtime.table_thread.run_beside`) that builds the grid
        planner's precomputed tables beside the caller, used from `adopt_tables` on (the plain
        search serves until then); None: made here."""
        self.cfg, self.world = cfg, world
        self._events = events
        self._stopwatch = stopwatch
        pc = cfg.planning
        self.planner = make_planner(cfg.planner, res_m=pc.res_m, inflate_m=pc.inflate_m, landmarks=pc.landmarks)
        self.layer: LocalLayer | None = None
        if hasattr(self.planner, "background"):
            self.planner.background = background_tables
        if hasattr(self.planner, "warm_up"):
            self.planner.warm_up()
        if hasattr(self.planner, "grid"):
            g = self.planner.grid(world)
            self.layer = LocalLayer(g.blocked.shape, g.res_m, g.x0_m, g.y0_m, pc.inflate_m, pc.lidar_min_hits,
                                    pc.lidar_robot_clearance_m)
        self._layer_seen = 0          # the layer's version the route was last checked against
        self._world_cells: np.ndarray | None = None   # the world map's obstacles on the layer's cells
        self.waypoints: list[Point] = []
        self.trajectory: Trajectory | None = None
        self._traj_tau = 0.0          # trajectory time reached (s), advanced slower when followers lag
        self._traj_at: float | None = None
        self.plan_info = PlanInfo(cfg.planner)
        self.replans = 0              # re-plans because the layer blocked the route, found or not
        self.replan_ms_max: float | None = None
        self.replan_ms: deque[float] = deque(maxlen=100)   # each one's wall time (ms), oldest first

    def tables_built(self) -> bool:
        """Whether the grid planner's background build has finished and waits to be adopted."""
        return hasattr(self.planner, "tables_built") and self.planner.tables_built() is not None

    def adopt_tables(self, now: float) -> None:
        """Every plan from now on reads the tables built in the background (waited for if still being
        built); recorded as `PlanningTablesReady`.  Nothing when there is no build to adopt."""
        build = self.planner.adopt_tables() if hasattr(self.planner, "adopt_tables") else None
        if build is None:
            return
        rows, cols = build.grid.blocked.shape
        # the rows made (fewer when fewer cells are reachable); a failed build is not asked again
        k = build.landmarks if build.error else build.grid.landmarks(build.landmarks).shape[1]
        ms = None if build.seconds is None else build.seconds * 1e3
        self._events.record(PlanningTablesReady(rows, cols, k, build.table, ms, build.error), now)

    # -- goals --------------------------------------------------------------------------
    def check_goals(self, goals: list[Point], start: Point | None, appended: bool) -> None:
        """Raise `GoalRejected` naming the first goal that cannot be queued; ``start``: where the first
        must be reached from (the leader, or the last queued goal when ``appended``), None if unknown."""
        for i, (x, y) in enumerate(goals):
            if not (math.isfinite(x) and math.isfinite(y)):
                raise GoalRejected(i, (x, y), "is not a finite point")
            self.world.check_goal(i, x, y, self.cfg.mission.goal_clearance_m)
            self._check_in_layer(i, (x, y))
        if not hasattr(self.planner, "grid"):
            return
        prev = start
        for i, goal in enumerate(goals):
            if prev is not None:
                try:
                    self.planner.plan(self.world, prev, goal, self.overlay())
                except PlanningError as exc:
                    where = "the leader" if i == 0 and not appended else f"({prev[0]:g}, {prev[1]:g})"
                    raise GoalRejected(i, goal, f"is unreachable from {where}: {getattr(exc, 'code', '')}: {exc}") \
                        from None
            prev = goal

    def _check_in_layer(self, index: int, goal: Point) -> None:
        """A goal on a cell that the drone map or the lidar blocked (inflated) is refused."""
        layer = self.layer
        if layer is None:
            return
        r, c = self.planner.grid(self.world).cell_of(*goal)
        if 0 <= r < layer.shape[0] and 0 <= c < layer.shape[1] and layer.overlay()[r, c]:
            raise GoalRejected(index, goal, f"is within {layer.inflate_m:g} m of an obstacle seen by "
                                            f"{' and '.join(layer.sources_near(r, c))}")

    # -- what the leader's lidar and the drone map saw ------------------------------------
    def add_scan(self, pose: Pose, angle_min_rad: float, angle_increment_rad: float, ranges_m: np.ndarray,
                 range_max_m: float, robots: list[Point], margins_m: list[float] | None = None) -> None:
        """A scan taken at ``pose`` (the leader's, or a follower's); returns near ``robots`` (the rest
        of the group, each ``margins_m`` more unsure) are not obstacles."""
        if self.layer is not None:
            self.layer.add_scan((pose.x, pose.y, pose.yaw), angle_min_rad, angle_increment_rad, ranges_m,
                                range_max_m, robots, margins_m)

    def set_drone_obstacles(self, polygons_m: list) -> None:
        if self.layer is not None and self.cfg.planning.drone_obstacles:
            self.layer.set_drone_obstacles(polygons_m)

    def seen(self) -> list[np.ndarray]:
        """The obstacle cells the lidar and the drone map added (not inflated)."""
        layer = self.layer
        return [layer.lidar_mask(), layer.drone.astype(bool)] if layer is not None else []

    def reachable_slot(self, slot_xy: Point, follower_xy: Point, others_xy: list[Point] = ()) -> Point:
        """A follower's slot (world m) moved, when it must be, to the nearest place clear of every
        obstacle the station knows by ``mission.slot_clearance_m`` and in the follower's straight
        sight past the obstacles and the other robots (``others_xy``)
        (`fleetd.formation.slot_clearance`); as it is without a grid or with the clearance 0."""
        layer, m = self.layer, self.cfg.mission
        if layer is None or m.slot_clearance_m <= 0:
            return slot_xy
        if self._world_cells is None:
            self._world_cells = rasterise(layer.shape, layer.res_m, layer.x0_m, layer.y0_m,
                                          [ob.polygon.array for ob in self.world.obstacles])
        clear = layer.clearance(self._world_cells, m.slot_clearance_m)
        solid = layer.clearance(self._world_cells, min(m.robot_radius_m, m.slot_clearance_m))
        if others_xy:                  # a robot in the way blocks the sight as a rock does
            solid = solid.copy()
            r_px = max(1, int(round(2 * m.robot_radius_m / layer.res_m)))
            for x, y in others_xy:
                centre = (int((x - layer.x0_m) / layer.res_m), int((y - layer.y0_m) / layer.res_m))
                cv2.circle(solid.view(np.uint8), centre, r_px, 1, -1)
        got = reachable_place(slot_xy, follower_xy, clear, solid, layer.res_m, layer.x0_m, layer.y0_m,
                              m.slot_max_shift_m)
        return slot_xy if got is None else got

    def overlay(self):
        """The cells the lidar and the drone map blocked, over the planning grid (None without a grid)."""
        return self.layer.overlay() if self.layer is not None else None

    # -- following it -------------------------------------------------------------------
    def clear(self) -> None:
        self.waypoints = []

    def ensure(self, leader: Pose, v_mps: float, goal: Point, now: float) -> bool:
        """A route from ``leader`` to ``goal``: planned when there is none for this goal, re-planned when
        the layer blocked it; False while there is none (the group holds)."""
        here = (leader.x, leader.y)
        blocked = bool(self.waypoints) and self.waypoints[-1] == goal and not self._still_clear(here)
        if self.waypoints and self.waypoints[-1] == goal and not blocked:
            return True
        info = self.plan_info
        if info.error is not None and info.goal == goal and now - info.stamp_s < PLAN_RETRY_S:
            return False
        reason = "the lidar or the drone map blocked the route" if blocked else \
            "retry after a failed plan" if info.error is not None and info.goal == goal else "new goal"
        return self._plan(here, leader.yaw, v_mps, goal, now, reason, blocked)

    def _still_clear(self, start: Point) -> bool:
        """After the planning layer changed (lidar or drone map): is the remaining route still free?"""
        layer = self.layer
        if layer is None or layer.version == self._layer_seen or not self.waypoints:
            return True
        self._layer_seen = layer.version
        return not self.planner.route_blocked(self.world, start, self.waypoints, layer.core())

    def _plan(self, start: Point, yaw: float, v_mps: float, goal: Point, now: float, reason: str,
              replan: bool) -> bool:
        info = self.plan_info
        if self.layer is not None:
            self._layer_seen = self.layer.version
        t0 = self._stopwatch() if self._stopwatch else None
        try:
            route = self.planner.plan(self.world, start, goal, self.overlay())
            error = None
        except PlanningError as exc:
            route, error = [], f"{getattr(exc, 'code', 'planning_error')}: {exc}"
        ms = None if t0 is None else (self._stopwatch() - t0) * 1000.0
        if replan:
            self.replans += 1
            if ms is not None:
                self.replan_ms_max = ms if self.replan_ms_max is None else max(self.replan_ms_max, ms)
                self.replan_ms.append(ms)
        expansions = getattr(self.planner, "last_expansions", None)
        if error is None:
            pts = [start] + list(route)
            length = sum(math.dist(a, b) for a, b in zip(pts[:-1], pts[1:]))
            self._events.record(RoutePlanned(goal, self.planner.name, reason, replan, len(route), length, ms,
                                             expansions), now)
        elif (error, goal) != (info.error, info.goal):
            self._events.record(PlanFailed(goal, self.planner.name, reason, error), now)
        self.plan_info = PlanInfo(self.planner.name, now, goal, error, ms, info.count + 1, expansions)
        self.waypoints = list(route)
        self.trajectory = None
        if error is None and self.cfg.mission.leader_reference == "trajectory" and route:
            self._start_trajectory(start, yaw, v_mps, route)
        return error is None

    def next_waypoint(self, leader: Pose) -> Point:
        """The waypoint the leader heads for, dropping the first once it is within the goal tolerance."""
        if len(self.waypoints) > 1 and leader.distance_to(*self.waypoints[0]) <= self.cfg.mission.goal_tolerance_m:
            self.waypoints.pop(0)
        return self.waypoints[0]

    def _start_trajectory(self, start: Point, yaw: float, v_mps: float, route: list[Point]) -> None:
        m = self.cfg.mission
        lim = TrajectoryLimits(m.leader_speed_mps, m.leader_turn_rate_radps, m.leader_accel_mps2)
        clear = None
        if hasattr(self.planner, "grid"):
            grid = self.planner.grid(self.world)
            clear = lambda a, b: in_sight(grid.blocked, grid.cell_of(*a), grid.cell_of(*b))  # noqa: E731
        v0 = max(0.0, v_mps)
        try:
            self.trajectory = plan_trajectory([start] + list(route), lim, clear=clear, initial_yaw=yaw,
                                              v_start=v0 if v0 > 0.05 else 0.0)
        except ValueError:   # start and goal the same point
            self.trajectory = None
        self._traj_tau, self._traj_at = 0.0, None

    def reference(self, factor: float, now: float, leader: Pose) -> tuple[Pose, float, float]:
        """The leader's moving reference on the trajectory (pose, v m/s, omega rad/s); its clock runs at
        ``factor`` of real time (followers lagging slow it down), and slower still while ``leader`` is
        more than ``mission.reference_slowdown_m`` from where the reference is (held beyond
        ``mission.reference_stop_m``): the reference waits for a leader that was held up."""
        m = self.cfg.mission
        if self._traj_at is not None:
            x, y = self.trajectory.at(self._traj_tau)[:2]
            factor *= lag_factor(leader.distance_to(x, y), m.reference_slowdown_m, m.reference_stop_m)
            self._traj_tau += max(0.0, now - self._traj_at) * factor
        self._traj_at = now
        x, y, yaw, v, w = self.trajectory.at(self._traj_tau)
        return Pose(x, y, yaw), v * factor, w * factor
