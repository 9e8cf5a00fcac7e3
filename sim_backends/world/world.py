"""`SimWorld`: the simulated world, its robots and their sensors, stepped on a simulated clock.

Pure apart from its own state: randomness comes from the seeded generator it is given,
time only advances through `step`.  Outputs are wire messages, exactly what a hardware
driver would publish; inputs are velocity commands with a deadline (a robot whose last
command expired brakes to a stop, as a motor board with a watchdog does).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agents.geometry import wrap_angle
from agents.wire.messages import (
    CollisionEvent,
    GpsFix,
    LidarScan,
    Odometry,
    Pose2D,
    SimTruth,
    TruthRobot,
    VelocityCommand,
    WireModel,
)
from fleetd.mapping.polygon import Polygon
from sim_backends.models.kinematics import UnicycleLimits, UnicycleState, unicycle_step
from sim_backends.models.lidar import cast_rays
from sim_backends.config.scenario import RobotSpec, Scenario


# Robot-to-obstacle clearance is tracked within this distance (farther is "far", not measured).
OBSTACLE_WATCH_M = 5.0
OBSTACLE_WATCH_EVERY = 5   # physics steps between two such measurements (every step once in contact range)


@dataclass
class _Robot:
    spec: RobotSpec
    state: UnicycleState
    limits: UnicycleLimits
    odom: list[float]                       # x, y, yaw in the drifting odom frame
    cmd: VelocityCommand | None = None
    next_due: dict[str, float] = field(default_factory=dict)


@dataclass
class StepOutput:
    """Messages produced by one `SimWorld.step`: (robot_id, sensor, message) and new contacts."""

    sensors: list[tuple[str, str, WireModel]]
    collisions: list[CollisionEvent]


class SimWorld:
    def __init__(self, scenario: Scenario, rng: np.random.Generator):
        self.scenario = scenario
        self.rng = rng
        self.t = 0.0
        self.robots: dict[str, _Robot] = {}
        for spec in scenario.robots:
            x, y, yaw = spec.pose
            lim = spec.limits
            self.robots[spec.id] = _Robot(
                spec, UnicycleState(x, y, yaw), UnicycleLimits(lim.v_max_mps, lim.omega_max_radps, lim.accel_mps2, lim.alpha_radps2,
                                                              lim.brake_mps2, lim.brake_alpha_radps2),
                [0.0, 0.0, 0.0], next_due={"odom": 0.0, "gps": 0.0, "scan": 0.0})
        self._obstacles = [(o, Polygon(tuple(o.polygon_m))) for o in scenario.world.obstacles]
        self._contacts: set[tuple[str, str]] = set()
        self.collision_count = 0
        self.min_robot_distance = math.inf       # centre-to-centre, metres
        self.min_robot_clearance = math.inf      # surface-to-surface, metres
        self.min_obstacle_clearance = math.inf   # robot surface to obstacle, metres (within OBSTACLE_WATCH_M)
        self._watch_tick = 0

    # -- inputs --
    def set_velocity(self, cmd: VelocityCommand) -> bool:
        robot = self.robots.get(cmd.robot_id)
        if robot is None:
            return False
        robot.cmd = cmd
        return True

    # -- geometry --
    def active_obstacles(self) -> list[tuple[str, Polygon]]:
        return [(spec.name, poly) for spec, poly in self._obstacles if spec.appear_at_s <= self.t]

    def obstacles_from_air(self) -> list[tuple[str, Polygon]]:
        """The obstacles present now that the drone's camera shows."""
        return [(spec.name, poly) for spec, poly in self._obstacles if spec.appear_at_s <= self.t and spec.seen_from_air]

    # -- stepping --
    def step(self, dt: float) -> StepOutput:
        self.t += dt
        for robot in self.robots.values():
            cmd = robot.cmd
            live = cmd is not None and self.t <= cmd.deadline_s
            v_cmd, w_cmd = (cmd.v_mps, cmd.omega_radps) if live else (0.0, 0.0)
            before = robot.state
            # a halt, and the board's own timeout on an expired command, brake at the braking limits
            robot.state = unicycle_step(before, v_cmd, w_cmd, robot.limits, dt, brake=not live or cmd.brake)
            self._advance_odometry(robot, before, robot.state)
        collisions = self._detect_collisions()
        sensors: list[tuple[str, str, WireModel]] = []
        for rid, robot in self.robots.items():
            spec = robot.spec
            rates = {"odom": spec.odometry.rate_hz,
                     "gps": spec.gps.rate_hz if spec.gps else None,
                     "scan": spec.lidar.rate_hz if spec.lidar else None}
            for sensor, rate in rates.items():
                if rate is None or self.t + 1e-9 < robot.next_due[sensor]:
                    continue
                robot.next_due[sensor] = max(robot.next_due[sensor] + 1.0 / rate, self.t)
                sensors.append((rid, sensor, self._measure(robot, sensor)))
        return StepOutput(sensors, collisions)

    def _advance_odometry(self, robot: _Robot, a: UnicycleState, b: UnicycleState) -> None:
        spec = robot.spec.odometry
        ds = math.hypot(b.x - a.x, b.y - a.y) * (1 if b.v >= 0 else -1)
        dyaw = wrap_angle(b.yaw - a.yaw)
        ds_meas = ds * spec.scale + self.rng.normal(0.0, spec.dist_std_sqrt_m * math.sqrt(abs(ds))) if ds else 0.0
        dyaw_meas = dyaw + self.rng.normal(0.0, spec.yaw_std_sqrt_rad * math.sqrt(abs(dyaw))) if dyaw else 0.0
        ox, oy, oyaw = robot.odom
        heading = oyaw + 0.5 * dyaw_meas
        robot.odom = [ox + ds_meas * math.cos(heading), oy + ds_meas * math.sin(heading), wrap_angle(oyaw + dyaw_meas)]

    def _measure(self, robot: _Robot, sensor: str) -> WireModel:
        s, rid = robot.state, robot.spec.id
        if sensor == "odom":
            ox, oy, oyaw = robot.odom
            return Odometry(stamp_s=self.t, robot_id=rid, x_m=ox, y_m=oy, yaw_rad=oyaw, v_mps=s.v, omega_radps=s.omega)
        if sensor == "gps":
            std = robot.spec.gps.std_m
            nx, ny = self.rng.normal(0.0, std, size=2)
            return GpsFix(stamp_s=self.t, robot_id=rid, x_m=s.x + nx, y_m=s.y + ny, std_m=std)
        lidar = robot.spec.lidar
        rel = -0.5 * lidar.fov_rad + lidar.fov_rad * np.arange(lidar.beams) / lidar.beams
        segments = [poly.edges() for _, poly in self.active_obstacles()]
        discs = [(o.state.x, o.state.y, o.spec.radius_m) for o in self.robots.values() if o is not robot]
        ranges = cast_rays((s.x, s.y), s.yaw + rel, lidar.range_max_m,
                           np.vstack(segments) if segments else np.empty((0, 4)),
                           np.asarray(discs) if discs else np.empty((0, 3)))
        if lidar.std_m > 0:
            ranges = ranges + self.rng.normal(0.0, lidar.std_m, size=ranges.shape)
        ranges = np.where(np.isfinite(ranges), np.clip(ranges, 0.0, lidar.range_max_m), np.inf)
        return LidarScan(stamp_s=self.t, robot_id=rid, angle_min_rad=float(rel[0]),
                         angle_increment_rad=lidar.fov_rad / lidar.beams, range_max_m=lidar.range_max_m,
                         ranges_m=tuple(ranges.tolist()))

    def _detect_collisions(self) -> list[CollisionEvent]:
        contacts: dict[tuple[str, str], str] = {}
        robots = list(self.robots.values())
        self._watch_tick = (self._watch_tick + 1) % OBSTACLE_WATCH_EVERY
        watch = self._watch_tick == 0   # the clearance to obstacles farther than a robot's radius: not every step
        for i, a in enumerate(robots):
            for b in robots[i + 1:]:
                d = math.hypot(a.state.x - b.state.x, a.state.y - b.state.y)
                self.min_robot_distance = min(self.min_robot_distance, d)
                clearance = d - a.spec.radius_m - b.spec.radius_m
                self.min_robot_clearance = min(self.min_robot_clearance, clearance)
                if clearance < 0:
                    contacts[(a.spec.id, b.spec.id)] = "robot"
            for name, poly in self.active_obstacles():
                r = a.spec.radius_m
                near = poly.near(a.state.x, a.state.y, r)
                if near or (watch and poly.near(a.state.x, a.state.y, r + OBSTACLE_WATCH_M)):
                    gap = poly.distance(a.state.x, a.state.y) - r
                    self.min_obstacle_clearance = min(self.min_obstacle_clearance, gap)
                    if near and gap < 0:
                        contacts[(a.spec.id, name)] = "obstacle"
            x0, y0, x1, y1 = self.scenario.world.bounds_m
            r = a.spec.radius_m
            if not (x0 + r <= a.state.x <= x1 - r and y0 + r <= a.state.y <= y1 - r):
                contacts[(a.spec.id, "bounds")] = "bounds"
        events = [CollisionEvent(stamp_s=self.t, a=k[0], b=k[1], what=what)
                  for k, what in contacts.items() if k not in self._contacts]
        self._contacts = set(contacts)
        self.collision_count += len(events)
        return events

    def truth(self) -> SimTruth:
        return SimTruth(stamp_s=self.t, collisions=self.collision_count, robots=tuple(
            TruthRobot(robot_id=rid, pose=Pose2D(x_m=r.state.x, y_m=r.state.y, yaw_rad=r.state.yaw),
                       v_mps=r.state.v, omega_radps=r.state.omega)
            for rid, r in self.robots.items()))
