"""Scenario files (TOML): the world, the robots and their sensors, the mission.  See docs/scenario.md."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, model_validator

from agents.config.bus import BusConfig
from agents.config.loading import FrozenConfig, load_config
from agents.wire.messages import RobotRole
from fleetd.config import CameraConfig, OriginConfig
from fleetd.mapping.polygon import Polygon
from fleetd.mapping.world_map import Obstacle, WorldMap

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"

Point = tuple[float, float]


class ScenarioMeta(FrozenConfig):
    name: str
    description: str = ""
    seed: int = 0
    time_limit_s: float = Field(default=300.0, gt=0)


class ObstacleSpec(FrozenConfig):
    name: str
    polygon_m: Annotated[list[Point], Field(min_length=3)]
    # Simulated seconds at which the obstacle appears (0: there from the start).
    appear_at_s: float = Field(default=0.0, ge=0)
    # False: the drone's camera does not show it (under a canopy, or too low and dull to tell from
    # the ground); the lidar still does.
    seen_from_air: bool = True


class WorldSpec(FrozenConfig):
    # x_min, y_min, x_max, y_max in metres (local ENU frame).
    bounds_m: tuple[float, float, float, float]
    origin: OriginConfig = OriginConfig()
    obstacles: list[ObstacleSpec] = []
    # What the station is told of this world before the mission: "full" (the bounds and every
    # obstacle present at t = 0), "bounds" (the area's limits and nothing inside) or "none"
    # (not even those: the station takes the robots' and goals' box plus a margin).
    prior: Literal["none", "bounds", "full"] = "bounds"

    @model_validator(mode="after")
    def _bounds_ordered(self) -> "WorldSpec":
        x0, y0, x1, y1 = self.bounds_m
        if not (x1 > x0 and y1 > y0):
            raise ValueError("bounds_m must be [x_min, y_min, x_max, y_max] with max > min")
        for ob in self.obstacles:
            Polygon(tuple(ob.polygon_m))  # raises on a degenerate polygon
        return self


class ClockSpec(FrozenConfig):
    physics_hz: float = Field(default=100.0, gt=0, le=2000)
    # Simulated seconds per wall second in the distributed runtime.
    speed_factor: float = Field(default=1.0, gt=0, le=100)


class LimitsSpec(FrozenConfig):
    v_max_mps: float = Field(default=1.0, gt=0)
    omega_max_radps: float = Field(default=1.5, gt=0)
    accel_mps2: float = Field(default=1.0, gt=0)
    alpha_radps2: float = Field(default=4.0, gt=0)
    # The emergency deceleration of the motor board, used for halts (VelocityCommand.brake).
    brake_mps2: float = Field(default=4.0, gt=0)
    brake_alpha_radps2: float = Field(default=12.0, gt=0)


class OdometrySpec(FrozenConfig):
    rate_hz: float = Field(default=50.0, gt=0)
    # Random-walk noise: 1-sigma error per sqrt(metre) and per sqrt(radian) travelled.
    dist_std_sqrt_m: float = Field(default=0.01, ge=0)
    yaw_std_sqrt_rad: float = Field(default=0.01, ge=0)
    # Systematic wheel-scale error (1.0: perfect calibration).
    scale: float = Field(default=1.0, gt=0)


class GpsSpec(FrozenConfig):
    rate_hz: float = Field(default=5.0, gt=0)
    std_m: float = Field(default=0.2, gt=0)


class LidarSpec(FrozenConfig):
    rate_hz: float = Field(default=10.0, gt=0)
    beams: int = Field(default=360, ge=1, le=4096)
    fov_rad: float = Field(default=6.283185307179586, gt=0, le=6.283185307179586)
    range_max_m: float = Field(default=12.0, gt=0)
    std_m: float = Field(default=0.01, ge=0)


class HardwareSpec(FrozenConfig):
    """The robot presented as hardware instead of on the bus (docs/hardware.md): ``mavlink_rover``
    (an ArduPilot Rover flight controller over MAVLink 2, for the ``mavlink`` driver) or
    ``parts`` (a RoboClaw and, where the robot has them, an RPLIDAR and an NMEA receiver read by
    a real gpsd, each on a pty, for the ``parts`` driver), driven by the simulated world."""

    kind: Literal["mavlink_rover", "parts"]
    # parts: the wheels the RoboClaw drives (its encoders count what the world's odometry measures).
    counts_per_rev: float = Field(default=1440.0, gt=0)
    wheel_diameter_m: float = Field(default=0.15, gt=0)
    track_m: float = Field(default=0.40, gt=0)
    # parts: the RPLIDAR's mounting (a cable at the back is usual: yaw pi; the driver turns it round).
    lidar_mount_yaw_rad: float = 3.141592653589793
    # mavlink_rover: the estimator's start-up (GPS fix, then the EKF's origin), simulated s,
    # and its failsafe on a silent companion (FS_GCS_ENABLE).
    gps_fix_s: float = Field(default=2.0, ge=0)
    origin_s: float = Field(default=4.0, ge=0)
    fs_gcs_enable: bool = True


class RobotSpec(FrozenConfig):
    id: str = Field(pattern=r"^[A-Za-z0-9_\-]+$")
    role: RobotRole = RobotRole.FOLLOWER
    # x_m, y_m, yaw_rad in the world frame.
    pose: tuple[float, float, float]
    radius_m: float = Field(default=0.25, gt=0)
    limits: LimitsSpec = LimitsSpec()
    odometry: OdometrySpec = OdometrySpec()
    gps: GpsSpec | None = GpsSpec()
    lidar: LidarSpec | None = None
    # "dwa": the agent bends its tracking command round what its lidar sees (needs a lidar).
    local_planner: Literal["none", "dwa"] = "none"
    # The law that tracks the robot's slot or reference (agents.control.REGISTRY), and its gains.
    track_law: str = "slot_pursuit"
    track_gains: dict[str, float] = {}
    # The law that takes the robot to a new slot while the group re-forms, and its gains.
    reform_law: str = "slot_pursuit"
    reform_gains: dict[str, float] = {}
    # The ArUco marker (DICT_4X4_50) on the robot's top; default: its position in the list, from 1.
    marker_id: int | None = Field(default=None, ge=0, le=49)
    # Presented as hardware (a Rover flight controller, or a board's devices) rather than on the bus.
    hardware: HardwareSpec | None = None


class DroneLimitsSpec(FrozenConfig):
    speed_mps: float = Field(default=8.0, gt=0)
    accel_mps2: float = Field(default=3.0, gt=0)
    climb_mps: float = Field(default=2.5, gt=0)
    descent_mps: float = Field(default=1.5, gt=0)
    yaw_rate_radps: float = Field(default=1.5, gt=0)


class BatterySpec(FrozenConfig):
    capacity_mah: float = Field(default=5000.0, gt=0)
    cells: int = Field(default=4, ge=1, le=14)
    hover_current_a: float = Field(default=18.0, ge=0)
    idle_current_a: float = Field(default=0.4, ge=0)
    # Start charge as a fraction of capacity.
    initial_charge: float = Field(default=1.0, gt=0, le=1)


class DroneCameraSpec(CameraConfig):
    """The drone's downward camera: the station's intrinsics (pixels) plus rate and image degradations."""

    rate_hz: float = Field(default=2.0, gt=0, le=30)
    noise_std: float = Field(default=3.0, ge=0)
    # 1-sigma of the attitude jitter added to each frame, rad.
    jitter_rad: float = Field(default=0.003, ge=0)
    # Exposure varies frame to frame by this fraction (1-sigma), around 1.
    exposure_std: float = Field(default=0.05, ge=0)
    jpeg_quality: int = Field(default=85, ge=10, le=100)
    texture_m_per_px: float = Field(default=0.05, gt=0)
    marker_size_m: float = Field(default=0.4, gt=0)


class DroneEstimatorSpec(FrozenConfig):
    """When the simulated autopilot's GPS and EKF are ready, in simulated seconds after boot.

    ArduCopter SITL 4.7 took about 15 s to set its EKF origin and 36-42 s to allow arming;
    the defaults are shorter so tests stay quick, the order is the same: a GPS fix first,
    then the EKF origin (until then GLOBAL_POSITION_INT is all zeros and the position modes
    are refused), then an absolute position (until then arming in a position mode is
    refused with "Arm: Need Position Estimate")."""

    gps_fix_s: float = Field(default=2.0, ge=0)
    origin_s: float = Field(default=6.0, ge=0)
    arm_ready_s: float = Field(default=10.0, ge=0)

    @model_validator(mode="after")
    def _in_order(self) -> "DroneEstimatorSpec":
        if not self.gps_fix_s <= self.origin_s <= self.arm_ready_s:
            raise ValueError(f"drone.estimator: gps_fix_s ({self.gps_fix_s:g}) <= origin_s ({self.origin_s:g}) <= "
                             f"arm_ready_s ({self.arm_ready_s:g}) is needed: the EKF takes its origin from the GPS, "
                             f"and an absolute position after its origin")
        return self


class DroneSpec(FrozenConfig):
    """The accompanying multirotor (simulated ArduCopter), started landed and disarmed."""

    id: str = Field(default="drone1", pattern=r"^[A-Za-z0-9_\-]+$")
    system_id: int = Field(default=1, ge=1, le=255)
    camera: DroneCameraSpec = DroneCameraSpec()
    # Start (home) position on the ground, x_m, y_m in the world frame, and yaw.
    home_m: tuple[float, float] = (0.0, -5.0)
    yaw_rad: float = 0.0
    limits: DroneLimitsSpec = DroneLimitsSpec()
    battery: BatterySpec = BatterySpec()
    # The drone's telemetry errors, constant over a flight: its GNSS receiver's offset from the
    # robots' frame (x, y, m) and its compass's heading error (deg).  Its frames' headers carry
    # them; the station's tie of the drone map to the leader's SLAM map (S5) takes them out.
    telemetry_offset_m: tuple[float, float] = (0.0, 0.0)
    telemetry_yaw_deg: float = Field(default=0.0, ge=-30, le=30)
    estimator: DroneEstimatorSpec = DroneEstimatorSpec()
    # Autopilot parameters set at boot, by ArduCopter name (sim_backends.models.autopilot_params):
    # what the vehicle's owner would have configured, e.g. FS_GCS_ENABLE = 1 (its default is 0).
    params: dict[str, float] = {}

    @model_validator(mode="after")
    def _known_params(self) -> "DroneSpec":
        from sim_backends.models.autopilot_params import ParamSet

        for name, value in self.params.items():
            why = ParamSet().set(name, value)
            if why:
                raise ValueError(f"drone.params.{name}: {why}")
        return self


class MissionSpec(FrozenConfig):
    goals_m: Annotated[list[Point], Field(min_length=1)]
    formation: str = "wedge"
    spacing_m: float = Field(default=2.0, gt=0)
    # Slots behind the leader along its trail, or rigid in its frame (docs/formation.md).
    formation_frame: Literal["trail", "leader"] = "leader"
    leader_speed_mps: float = Field(default=0.6, gt=0)
    # The station's global planner (fleetd.planning.PLANNERS): straight_line, astar, jump_point, dstar_lite.
    planner: str = "straight_line"
    # How far the grid planners keep the leader from obstacles (for a formation: its half-width).
    planner_inflate_m: float = Field(default=0.6, ge=0)
    # "trajectory": the leader is sent a moving reference along the planned route (S8).
    leader_reference: Literal["waypoints", "trajectory"] = "waypoints"
    # The station chooses the shape from the free width ahead, among these (docs/formation.md).
    formation_auto: bool = False
    formation_preference: tuple[str, ...] = ("wedge", "column")
    # How followers move while re-forming (S12): direct, yield (the thesis's rule) or capt.
    reform_mode: Literal["direct", "yield", "capt", "guarded"] = "guarded"
    # The station's mission.slot_clearance_m: slots a follower cannot reach give way (0: off).
    slot_clearance_m: float = Field(default=0.0, ge=0)


class Scenario(FrozenConfig):
    scenario: ScenarioMeta
    world: WorldSpec
    clock: ClockSpec = ClockSpec()
    robots: Annotated[list[RobotSpec], Field(min_length=1)]
    drone: DroneSpec | None = None
    mission: MissionSpec

    @model_validator(mode="after")
    def _one_leader(self) -> "Scenario":
        ids = [r.id for r in self.robots]
        if len(set(ids)) != len(ids):
            raise ValueError(f"robot ids must be unique, got {ids}")
        leaders = [r.id for r in self.robots if r.role is RobotRole.LEADER]
        if len(leaders) != 1:
            raise ValueError(f"exactly one robot must have role 'leader', got {leaders or 'none'}")
        return self

    @property
    def leader(self) -> RobotSpec:
        return next(r for r in self.robots if r.role is RobotRole.LEADER)

    def marker_ids(self) -> dict[str, int]:
        """Each robot's ArUco marker: its ``marker_id``, else its position in the list from 1."""
        return {r.id: r.marker_id if r.marker_id is not None else k + 1 for k, r in enumerate(self.robots)}

    def prior_map(self, prior: str | None = None) -> WorldMap:
        """What the station knows before the mission, as ``prior`` (default: the world's ``prior``)
        says: the bounds and the obstacles present at t = 0, the bounds only, or neither."""
        prior = prior or self.world.prior
        x0, y0, x1, y1 = self.world.bounds_m
        if prior == "none":
            pts = [r.pose[:2] for r in self.robots] + [tuple(g) for g in self.mission.goals_m]
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            m = NO_PRIOR_MARGIN_M
            return WorldMap(min(xs) - m, min(ys) - m, max(xs) + m, max(ys) + m, ())
        obstacles = () if prior == "bounds" else tuple(
            Obstacle(o.name, Polygon(tuple(o.polygon_m))) for o in self.world.obstacles if o.appear_at_s == 0.0)
        return WorldMap(x0, y0, x1, y1, obstacles)


NO_PRIOR_MARGIN_M = 20.0    # prior "none": the box of the robots and goals, this much wider


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario by path, or by the name of a shipped one (``default``)."""
    p = Path(path)
    if not p.exists() and not p.suffix:
        p = SCENARIO_DIR / f"{path}.toml"
    return load_config(p, Scenario)


def shipped_scenarios() -> list[Path]:
    return sorted(SCENARIO_DIR.glob("*.toml"))


class SimBusFile(FrozenConfig):
    """The file ``fleet-sim serve --bus-config`` reads: the simulator's ``[bus]`` table."""

    bus: BusConfig
