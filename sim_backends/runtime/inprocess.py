"""The in-process runtime: simulator, agents and station stepped together on a simulated clock.

No Zenoh and no threads: messages are handed over as objects the moment they are
produced, so a run is deterministic for a given seed and runs as fast as the CPU allows.
The same `SimWorld`, `Agent` and `Station` components run in the distributed runtime.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from agents.agent import Agent
from agents.runtime.build_info import installed_version
from agents.wire.keys import FleetKeys
from agents.wire.messages import CollisionEvent, RobotRole
from fleetd.coordinator import CoordinatorState
from fleetd.mapping.occupancy import OCCUPIED, UNKNOWN, rasterise
from fleetd.station import Station
from fleetd.station.events import CoordinatorTransition
from sim_backends.config.process_configs import agent_config_for, station_config_for
from sim_backends.adapters.inprocess_driver import InProcessDriver
from sim_backends.world.metrics import FormationErrorStats, occupancy_iou, outline, time_in_states
from sim_backends.config.scenario import Scenario
from sim_backends.world import SimWorld


@dataclass
class MissionMetrics:
    success: bool
    scenario: str
    seed: int
    sim_time_s: float
    wall_time_s: float
    speed_factor: float
    goals_reached: int
    goals_total: int
    collisions: int
    min_robot_distance_m: float
    min_robot_clearance_m: float
    formation_error_mean_m: float
    formation_error_max_m: float
    final_state: str
    transitions: int
    min_obstacle_clearance_m: float | None = None   # None: no robot came within 5 m of an obstacle
    formation_error_rms_m: float = 0.0
    time_in_state_s: dict = field(default_factory=dict)
    formations: list = field(default_factory=list)      # the shapes the group took, in order
    planner: str = "straight_line"
    replans: int = 0
    replan_ms_max: float | None = None
    prior: str = "full"              # what the station knew beforehand: none, bounds or full
    map_frames_placed: int = 0       # drone frames the map placed (0: no drone)
    slam_keyframes: int = 0
    slam_loop_closures: int = 0
    estimator: str = "ekf"                   # the agents' localisation filter
    localisation_rms_m: float = 0.0          # every robot's estimate against the truth, RMS over the run
    localisation_heading_rms_deg: float = 0.0
    # The maps against the world at the end (`metrics.occupancy_iou`, planning-grid cells, 1 cell of
    # tolerance): the leader's lidar map against the obstacles' outlines, the drone's against the
    # obstacles its camera shows.  None: no such map.
    lidar_map_iou: float | None = None
    drone_map_iou: float | None = None
    map_ties: int = 0                        # S5 ties of the drone map to the SLAM map, and refusals
    map_tie_refusals: int = 0

    def as_dict(self) -> dict:
        d = asdict(self)
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in d.items()}


class InProcessRuntime:
    def __init__(self, scenario: Scenario, seed: int | None = None, agent_hz: float = 25.0, station_hz: float = 20.0,
                 with_drone: bool = True, estimator: str | None = None, camera_fixes: bool = True,
                 station_overrides: dict[str, object] | None = None, record: str | Path | None = None,
                 station_stalls: tuple[float, float] | None = None):
        """``estimator`` overrides every agent's (``fusion.estimator``); ``camera_fixes`` False keeps
        the drone's sightings from the agents (the map is still built); ``station_overrides`` set
        dotted keys of the station's config (`station_config_for`); ``record``: an MCAP file to
        record the run in, as fleetd records its missions (`fleetd.recording`, on the simulated clock);
        ``station_stalls`` = (every_s, stall_s): the station misses its ticks (no commands, no
        heartbeat) for the first ``stall_s`` of every ``every_s`` of simulated time, as an overloaded
        station does; the world and the agents run on."""
        self.scenario = scenario
        self.seed = scenario.scenario.seed if seed is None else seed
        self.world = SimWorld(scenario, np.random.default_rng(self.seed))
        cfg = station_config_for(scenario, clock="sim", overrides=station_overrides)
        # the session's epoch (agents refuse other sessions' commands), from the seed: a run repeats
        epoch = self.seed % 2 ** 62
        self.recorder = None
        if record is None:
            self.station = Station(cfg, stopwatch=time.perf_counter, epoch=epoch)
        else:
            from fleetd.recording.station_recorder import StationRecorder
            from fleetd.station.input_tape import TapedStation

            self.recorder = StationRecorder(cfg, epoch, installed_version(), "inprocess", Path(record),
                                            {"scenario": scenario.scenario.name, "seed": str(self.seed)})
            self.station = TapedStation(cfg, self.recorder.tape, stopwatch=time.perf_counter, epoch=epoch,
                                        version=installed_version())
        self.keys = FleetKeys(cfg.bus.fleet)
        self.drone = None
        if scenario.drone is not None and with_drone:
            from sim_backends.runtime.inprocess_drone import InProcessDrone

            self.drone = InProcessDrone(scenario, cfg, np.random.default_rng(self.seed + 1), self.recorder)
        self.agents: dict[str, Agent] = {}
        self.drivers: dict[str, InProcessDriver] = {}
        self.camera_fixes = camera_fixes
        for spec in scenario.robots:
            acfg = agent_config_for(scenario, spec, clock="sim")
            if estimator is not None:
                acfg = acfg.model_copy(update={"fusion": acfg.fusion.model_copy(update={"estimator": estimator})})
            self.agents[spec.id] = Agent(acfg)
            self.drivers[spec.id] = InProcessDriver(self.world, spec.id)
        hz = scenario.clock.physics_hz
        self.dt = 1.0 / hz
        self._agent_every = max(1, round(hz / agent_hz))
        self._station_every = max(1, round(hz / station_hz))
        self._tick = 0
        self.station_stalls = station_stalls
        self.formation = FormationErrorStats(frame=self.station.cfg.mission.formation_frame)
        self._formed_at = None   # the station's last (anchor, length) the metric has restarted its trail at
        self._leader = scenario.leader.id
        self._followers = [r.id for r in scenario.robots if r.role is RobotRole.FOLLOWER]
        self._events_seen = 0       # the station's event log, read with a cursor as any consumer does
        self._loc_sq_m2 = self._loc_sq_rad2 = 0.0
        self._loc_n = 0
        self.transitions: list[tuple[float, str]] = []   # (stamp s, target state)

    def step(self) -> None:
        """One physics step, then the agents and the station when their period comes."""
        self._tick += 1
        out = self.world.step(self.dt)
        now = self.world.t
        rec = self.recorder
        for ev in out.collisions:          # as the station records them from the bus
            if rec is not None:
                rec.bus_message(self.keys.sim_collision, CollisionEvent(stamp_s=now, a=ev.a, b=ev.b, what=ev.what), now)
            self.station.on_collision(ev.a, ev.b, ev.what, now)
        for rid, sensor, msg in out.sensors:
            self.drivers[rid].deliver(sensor, msg)
        if self.drone is not None and self.station.coordinator.state is not CoordinatorState.INITIAL:
            for fix in self.drone.step(now, self.world, self.station):
                if rec is not None:
                    rec.bus_message(self.keys.robot_camera_fix(fix.robot_id), fix, now)
                if self.camera_fixes:
                    self.agents[fix.robot_id].on_camera_fix(fix)
        if self._tick % self._agent_every == 0:
            states = []
            for rid, agent in self.agents.items():
                result = agent.step(now, self.drivers[rid].read())
                self.drivers[rid].set_velocity(result.velocity)
                self.station.on_robot_state(result.state, now)     # recorded on its key by the tape
                states.append(result.state)
                if result.scan_to_forward is not None:
                    if rec is not None:
                        rec.bus_message(self.keys.robot_scan(rid), result.scan_to_forward, now)
                    fix = self.station.on_scan(result.scan_to_forward, now)
                    if fix is not None:
                        if rec is not None:
                            rec.bus_message(self.keys.robot_slam_fix(fix.robot_id), fix, now)
                        self.agents[fix.robot_id].on_slam_fix(fix)
            for agent in self.agents.values():
                if agent.listens_to_peers:
                    for state in states:
                        agent.on_peer_state(state, now)
        if self._tick % self._station_every == 0 and not self._station_stalled(now):
            st = self.station.step(now)
            if rec is not None:
                self._record_step(st, now)
            for cmd in st.commands:
                self.agents[cmd.robot_id].on_command(cmd, now)
            for agent in self.agents.values():
                if st.heartbeat is not None:
                    agent.on_heartbeat(st.heartbeat, now)
                if st.group is not None:
                    agent.on_group(st.group, now)
            for logged in self.station.events.after(self._events_seen):
                self._events_seen = logged.seq
                if isinstance(logged.event, CoordinatorTransition):
                    self.transitions.append((logged.stamp_s, logged.event.target))
            self._localisation_error()
            if self.station.coordinator.state is CoordinatorState.KEEP_FORMATION and self._followers:
                truth = self.world.truth()
                if self.station.group.formation.formed_at is not self._formed_at:
                    self._formed_at = self.station.group.formation.formed_at
                    anchor, length = self._formed_at
                    self.formation.formed(truth, self._leader, anchor.yaw, length)
                self.formation.add(truth, self._leader, self.station.follower_offsets())

    def _station_stalled(self, now: float) -> bool:
        if self.station_stalls is None:
            return False
        every_s, stall_s = self.station_stalls
        return now % every_s < stall_s

    def _record_step(self, st, now: float) -> None:
        """What the station sent, as on the bus, and its decisions and picture (`StationRecorder`)."""
        rec = self.recorder
        for cmd in st.commands:
            rec.bus_message(self.keys.robot_cmd(cmd.robot_id), cmd, now)
        if st.heartbeat is not None:
            rec.bus_message(self.keys.station_heartbeat, st.heartbeat, now)
        if st.group is not None:
            rec.bus_message(self.keys.group_cmd, st.group, now)
        if rec.due("truth", now):
            rec.bus_message(self.keys.sim_truth, self.world.truth(), now)
        drone = None
        if self.drone is not None:
            s = self.drone.autopilot.state
            drone = (s.x, s.y, s.z, s.yaw)
        rec.after_step(self.station, now, drone_pose=drone)

    def _localisation_error(self) -> None:
        """Each agent's estimate against the truth, summed for the RMS figures."""
        for rid, agent in self.agents.items():
            est, true = agent.fusion.estimate.pose, self.world.robots[rid].state
            self._loc_sq_m2 += (est.x - true.x) ** 2 + (est.y - true.y) ** 2
            self._loc_sq_rad2 += math.remainder(est.yaw - true.yaw, 2 * math.pi) ** 2
            self._loc_n += 1

    def run(self, time_limit_s: float | None = None,
            until: Callable[[InProcessRuntime], bool] | None = None) -> MissionMetrics:
        """Run the scenario's mission to completion, the time limit (simulated s), or the first
        physics step after which ``until(self)`` is true."""
        limit = self.scenario.scenario.time_limit_s if time_limit_s is None else time_limit_s
        wall0 = time.perf_counter()
        for rid in self.agents:
            self.station.on_presence(rid, True, 0.0)
        # The robots report once before the mission starts, as over the bus.
        while self.world.t < 0.2:
            self.step()
        self.station.set_goals(list(self.scenario.mission.goals_m))
        self.station.start(self.world.t)
        started = False
        while self.world.t < limit:
            self.step()
            state = self.station.coordinator.state
            started = started or state is not CoordinatorState.INITIAL
            if started and state is CoordinatorState.INITIAL or until is not None and until(self):
                break
        wall = time.perf_counter() - wall0
        if self.recorder is not None:
            self.recorder.close()
        mission = self.station.mission
        done = mission.remaining == 0 and self.station.coordinator.state is CoordinatorState.INITIAL
        collisions = self.world.collision_count
        slam = self.station.slam.slam if self.station.slam is not None else None
        return MissionMetrics(
            success=bool(done and collisions == 0), scenario=self.scenario.scenario.name, seed=self.seed,
            sim_time_s=self.world.t, wall_time_s=wall, speed_factor=self.world.t / wall if wall > 0 else math.inf,
            goals_reached=len(mission.reached), goals_total=len(mission.goals), collisions=collisions,
            min_robot_distance_m=self.world.min_robot_distance, min_robot_clearance_m=self.world.min_robot_clearance,
            formation_error_mean_m=self.formation.mean, formation_error_max_m=self.formation.max,
            formation_error_rms_m=self.formation.rms,
            min_obstacle_clearance_m=(self.world.min_obstacle_clearance
                                      if math.isfinite(self.world.min_obstacle_clearance) else None),
            time_in_state_s=time_in_states(self.transitions, self.world.t),
            formations=[name for _, name in self.station.group.formation.changes],
            final_state=self.station.coordinator.state.value, transitions=len(self.transitions),
            planner=self.station.route.planner.name, replans=self.station.route.replans,
            replan_ms_max=self.station.route.replan_ms_max,
            prior=self.scenario.world.prior,
            map_frames_placed=self.drone.frames_placed if self.drone is not None else 0,
            slam_keyframes=len(slam.keyframes) if slam is not None else 0,
            slam_loop_closures=slam.loops_accepted if slam is not None else 0,
            estimator=next(iter(self.agents.values())).fusion.cfg.estimator,
            localisation_rms_m=math.sqrt(self._loc_sq_m2 / max(self._loc_n, 1)),
            localisation_heading_rms_deg=math.degrees(math.sqrt(self._loc_sq_rad2 / max(self._loc_n, 1))),
            **self._map_agreement(),
        )

    def _map_agreement(self) -> dict:
        """The IoU figures of the leader's and the drone's maps, and the drone map's S5 ties."""
        out: dict = {}
        layer = self.station.route.layer
        if layer is None:
            return out
        res, x0, y0 = layer.res_m, layer.x0_m, layer.y0_m

        def truth(obstacles, shape):
            return rasterise(shape, res, x0, y0, [poly.array for _, poly in obstacles]) > 0

        lidar = layer.lidar
        if lidar.scans:
            out["lidar_map_iou"] = occupancy_iou(lidar.occupied(), ~lidar.unknown(),
                                                 outline(truth(self.world.active_obstacles(), lidar.shape)))
        if self.drone is not None:
            out["map_ties"], out["map_tie_refusals"] = self.drone.map.tie.tied, self.drone.map.tie.refused
            layers = self.drone.map.layers
            if layers is not None:
                rows, cols = layer.shape
                grid = layers.obstacle_grid((x0, y0, x0 + cols * res, y0 + rows * res), res)
                out["drone_map_iou"] = occupancy_iou(grid.cells == OCCUPIED, grid.cells != UNKNOWN,
                                                     truth(self.world.obstacles_from_air(), grid.shape))
        return out
