"""The station's config file (TOML), documented in docs/config.md."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from agents.config.bus import BusConfig
from agents.config.loading import FrozenConfig
from agents.wire.messages import RobotRole
from fleetd.mapping.polygon import Polygon
from fleetd.mapping.world_map import Obstacle, WorldMap
from fleetd.perception.obstacles import ObstacleModel
from agents.config.params import config_model
from fleetd.mapping.map_tie import MapTieParams
from fleetd.slam.leader import LeaderSlamParams
from fleetd.drone.streams import DEFAULT_STREAMS, message_id


LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


class ApiAuthConfig(FrozenConfig):
    """``[api.auth]``: tokens with a role (``viewer``: read and stream; ``operator``: also command),
    kept hashed in ``<data_dir>/users.json`` and managed with ``fleetd users`` (docs/security.md)."""

    enabled: bool = True
    # How long a browser session lasts (the dashboard trades its token for a cookie: POST /api/v1/session).
    session_h: float = Field(default=12.0, gt=0, le=24 * 30)


class ApiConfig(FrozenConfig):
    host: str = "127.0.0.1"
    port: int = Field(default=8080, ge=0, le=65535)
    stream_hz: float = Field(default=10.0, gt=0, le=100)
    auth: ApiAuthConfig = ApiAuthConfig()
    # Host names (and addresses) the API answers to besides loopback and api.host: a request
    # with another Host header is refused (DNS rebinding), and so is one from a page of
    # another Origin.
    allowed_hosts: tuple[str, ...] = ()

    @model_validator(mode="after")
    def _no_open_network(self) -> "ApiConfig":
        if self.host not in LOOPBACK_HOSTS and not self.auth.enabled:
            raise ValueError(f"api.host = {self.host!r} without authentication would let anyone on the network command "
                             f"the robots: set api.auth.enabled = true (tokens: `fleetd users`), or bind 127.0.0.1")
        return self

    def hosts(self) -> tuple[str, ...]:
        """Every host name a request may name (the Host header without its port)."""
        own = () if self.host in ("0.0.0.0", "::") else (self.host,)
        return tuple(dict.fromkeys((*LOOPBACK_HOSTS, *own, *self.allowed_hosts)))


class ObstacleConfig(FrozenConfig):
    name: str
    polygon_m: Annotated[list[tuple[float, float]], Field(min_length=3)]


class OriginConfig(FrozenConfig):
    """The geodetic point at the local frame's origin (WGS84): GPS and MAVLink positions convert through it."""

    lat_deg: float = Field(default=50.8197, gt=-90, lt=90)
    lon_deg: float = Field(default=-0.1366, ge=-180, le=180)
    alt_m: float = 10.0


class MapConfig(FrozenConfig):
    """The prior map: world bounds (x_min, y_min, x_max, y_max, metres) and known obstacles."""

    bounds_m: tuple[float, float, float, float] = (-50.0, -50.0, 50.0, 50.0)
    origin: OriginConfig = OriginConfig()
    obstacles: list[ObstacleConfig] = []

    @model_validator(mode="after")
    def _valid(self) -> "MapConfig":
        self.world_map()
        return self

    def world_map(self) -> WorldMap:
        x0, y0, x1, y1 = self.bounds_m
        if not (x1 > x0 and y1 > y0):
            raise ValueError("bounds_m must be [x_min, y_min, x_max, y_max] with max > min")
        return WorldMap(x0, y0, x1, y1, tuple(Obstacle(o.name, Polygon(tuple(o.polygon_m))) for o in self.obstacles))


class MissionConfig(FrozenConfig):
    # The group's shape (fleetd.formation.shapes: wedge, column, line, grid, diamond, circle).
    formation: str = "wedge"
    spacing_m: float = Field(default=2.0, gt=0)
    # Where a slot behind the leader is (docs/formation.md): "trail", that far back along the path
    # the leader drove (a column drives where the leader drove), or "leader", rigid in its frame.
    formation_frame: Literal["trail", "leader"] = "leader"
    leader_speed_mps: float = Field(default=0.6, gt=0)
    follower_speed_mps: float = Field(default=1.0, gt=0)
    # The leader has reached a goal within this distance.
    goal_tolerance_m: float = Field(default=0.4, gt=0)
    # A goal must be at least this far from obstacles and the world's edge.
    goal_clearance_m: float = Field(default=0.5, ge=0)
    # The leader slows down when a follower is farther than this from its slot ...
    lag_slowdown_m: float = Field(default=0.8, gt=0)
    # ... and waits (speed limit 0) when one is farther than this.
    lag_stop_m: float = Field(default=2.5, gt=0)
    # Keeping formation, a follower's slot closer than this to an obstacle the station knows, or
    # out of the follower's sight, gives way to the nearest reachable place within
    # slot_max_shift_m of the follower (fleetd/formation/slot_clearance.py; 0: off, the default
    # until it is cheap enough and the S16 e2e run keeps its shapes with it: docs/formation.md).
    slot_clearance_m: float = Field(default=0.0, ge=0)
    slot_max_shift_m: float = Field(default=3.0, gt=0)
    # What the leader is sent: the next route waypoint (its slot law drives there), or a moving
    # reference along a time-parameterised trajectory of the route (for a tracking law, S8).
    leader_reference: Literal["waypoints", "trajectory"] = "waypoints"
    # The trajectory's clock slows when the leader is farther than the first behind its moving
    # reference, and stops beyond the second: a station that stalled (the robots halted without
    # its heartbeat) does not leave the reference running on ahead, for the leader to cut the
    # route's corners catching up (docs/planning.md, the leader on a trajectory).
    reference_slowdown_m: float = Field(default=0.5, gt=0)
    reference_stop_m: float = Field(default=1.0, gt=0)
    leader_turn_rate_radps: float = Field(default=0.8, gt=0)
    leader_accel_mps2: float = Field(default=0.4, gt=0)

    # Choose the shape from the free width ahead (docs/formation.md): the first of
    # ``formation_preference`` that fits, narrowing at once, widening with ``hysteresis_m`` to spare.
    formation_auto: bool = False
    formation_preference: tuple[str, ...] = ("wedge", "column")
    formation_lookahead_m: float = Field(default=8.0, gt=0)
    formation_margin_m: float = Field(default=0.3, ge=0)
    formation_hysteresis_m: float = Field(default=1.0, ge=0)
    robot_radius_m: float = Field(default=0.3, gt=0)
    # How followers move to new slots while re-forming (S12; docs/formation.md): "direct" (each on
    # its own), "yield" (the thesis's rule: the one nearer its slot waits within reform_safety_m),
    # "capt" (synchronised straight lines, falling back to "yield" where its condition fails),
    # "guarded" (each tick a point ahead on a heading that keeps reform_safety_m from every other
    # robot, the leader included: the only one that never drove through the leader turned around).
    reform_mode: Literal["direct", "yield", "capt", "guarded"] = "guarded"
    reform_safety_m: float = Field(default=1.0, gt=0)
    # At a goal where the way on turns by more than this from the leader's heading, the group
    # re-forms round the leader facing the next goal before it moves on (180: never): kept rigid
    # through a turn, the slots swing round the leader and a leader turned back drives through
    # its own followers (experiments/turn_sweep.py).
    reform_turn_deg: float = Field(default=60.0, ge=0, le=180)
    # A re-form in which no follower has come nearer its slot for this long (simulated or wall s)
    # ends with those short of their slots named (event reform_stalled); formation keeping goes on.
    reform_stall_s: float = Field(default=15.0, gt=0)

    @field_validator("formation_preference")
    @classmethod
    def _known_preference(cls, names: tuple[str, ...]) -> tuple[str, ...]:
        if not names:
            raise ValueError("needs at least one shape")
        for name in names:
            cls._known_formation(name)
        return names

    @field_validator("formation")
    @classmethod
    def _known_formation(cls, name: str) -> str:
        from fleetd.formation.shapes import SHAPES

        if name not in SHAPES:
            raise ValueError(f"unknown formation {name!r}; known: {', '.join(SHAPES)}")
        return name


class SafetyConfig(FrozenConfig):
    # Every slot command expires this long after it was sent.
    command_ttl_s: float = Field(default=0.5, gt=0)
    # Agents halt a robot at top speed after about 0.17 s without a heartbeat (their
    # watchdog.standstill_s less the braking time): 20 Hz leaves three beats of margin.
    heartbeat_hz: float = Field(default=20.0, gt=0)


class CameraConfig(FrozenConfig):
    width_px: int = Field(default=1280, gt=0)
    height_px: int = Field(default=960, gt=0)
    fx_px: float = Field(default=1000.0, gt=0)
    fy_px: float = Field(default=1000.0, gt=0)


class EscortConfig(FrozenConfig):
    lead_m: float = Field(default=4.0, ge=0)
    lookahead_m: float = Field(default=12.0, ge=0)
    margin_m: float = Field(default=3.0, ge=0)
    min_alt_m: float = Field(default=15.0, gt=0)
    max_alt_m: float = Field(default=60.0, gt=0)


class DroneConfig(FrozenConfig):
    """``[drone]``: the MAVLink link to the accompanying drone (docs/drone.md)."""

    # pymavlink connection URL: udpin:ADDRESS:14550 (the station's address on the vehicle's
    # network), udpout:HOST:PORT, tcp:HOST:PORT, /dev/ttyUSB0,57600
    url: str
    system_id: int = Field(default=1, ge=1, le=255)
    heartbeat_timeout_s: float = Field(default=3.0, gt=0)
    gcs_heartbeat_hz: float = Field(default=1.0, gt=0, le=50)
    # MAVLink 2 signing (32 raw bytes or 64 hex characters; the vehicle holds the same key):
    # required unless the link is on loopback, or allow_unsigned says otherwise (a bench only:
    # anyone on the link's network or radio could then command the vehicle).
    signing_key_file: str | None = None
    allow_unsigned: bool = False
    setpoint_hz: float = Field(default=2.0, gt=0, le=20)
    takeoff_alt_m: float = Field(default=15.0, gt=0.5, le=120)
    camera: CameraConfig = CameraConfig()
    escort: EscortConfig = EscortConfig()
    # The telemetry fleetd asks the vehicle for on every connect (MAV_CMD_SET_MESSAGE_INTERVAL),
    # message name -> Hz in the vehicle's time; the vehicle needs no MAVn_* stream parameters.
    streams: dict[str, Annotated[float, Field(gt=0, le=50)]] = Field(
        default_factory=lambda: dict(DEFAULT_STREAMS))
    # A telemetry value older than this (s) is reported null, with the reason.
    stale_after_s: float = Field(default=3.0, gt=0)
    # Taking off from the ground: how long to wait for the vehicle to be ready to arm (EKF
    # origin, position, pre-arm checks: 36-42 s on ArduCopter after boot), how long it may take
    # to climb to ``airborne_alt_m`` above home once armed, and that height, above which the
    # escort's setpoints start (a setpoint while still landed cancels ArduCopter's take-off).
    ready_timeout_s: float = Field(default=120.0, gt=0)
    climb_timeout_s: float = Field(default=30.0, gt=0)
    airborne_alt_m: float = Field(default=2.0, gt=0.2, le=50)
    # Where home is: ArduCopter moves it to wherever it arms.  Set this (x_m, y_m, world frame)
    # and fleetd sets home there with MAV_CMD_DO_SET_HOME after each arming, so RTL comes back to it.
    home_m: tuple[float, float] | None = None

    @field_validator("streams")
    @classmethod
    def _known_messages(cls, v: dict[str, float]) -> dict[str, float]:
        for name in v:
            message_id(name)      # ValueError naming the message
        return v

    @model_validator(mode="after")
    def _signed_off_loopback(self) -> "DroneConfig":
        if self.signing_key_file is None and not self.allow_unsigned and not mavlink_on_loopback(self.url):
            raise ValueError(f"drone.url = {self.url!r} is not on loopback: MAVLink signing is needed. Set "
                             f"drone.signing_key_file (`fleetd drone-key FILE` makes one; give the vehicle the same "
                             f"key: docs/drone.md), or drone.allow_unsigned = true on a bench")
        return self


def mavlink_on_loopback(url: str) -> bool:
    """Whether a pymavlink URL stays on this machine (udp/tcp to or on a loopback address)."""
    kind, sep, rest = url.partition(":")
    if not sep or kind not in ("udp", "udpin", "udpout", "udpbcast", "tcp", "tcpin"):
        return False                                   # a serial port or radio: over the air
    host = rest.rsplit(":", 1)[0].strip("[]").lower()
    return host == "localhost" or host == "::1" or host.startswith("127.")


class PlanningConfig(FrozenConfig):
    """``[planning]``: the grid the grid planners search (docs/planning.md)."""

    res_m: float = Field(default=0.25, gt=0)
    # Obstacles are inflated by this much: the robot's radius plus a margin (for a formation,
    # its half-width, so the followers pass too).
    inflate_m: float = Field(default=0.6, ge=0)
    # The leader's lidar: a cell is an obstacle after this many returns; returns this close to a
    # robot are the group itself.
    lidar_min_hits: int = Field(default=2, ge=1)
    lidar_robot_clearance_m: float = Field(default=1.0, ge=0)
    # The followers' scans go into the layer too (at their own fused poses; not into the SLAM):
    # what they see beside the leader's track is known, and their slots are kept clear of it.
    follower_scans: bool = True
    # The obstacles fleetd derives from the drone's frames (S3) block the planning grid too.
    drone_obstacles: bool = True
    # jump_point: landmarks of the differential heuristic, computed on the map's grid once per
    # map (0: the octile distance only), 4 bytes a landmark a cell.  Two keep most of sixteen's
    # speed at an eighth of the memory and build time (docs/planning.md, "How many landmarks").
    landmarks: int = Field(default=2, ge=0, le=64)


class OccupancyConfig(FrozenConfig):
    res_m: float = Field(default=0.25, gt=0)
    # Cells within this distance of an obstacle are occupied (the robots' radius plus a margin).
    inflate_m: float = Field(default=0.35, ge=0)
    # A cell is seen (free unless occupied) when at least this share of it was covered by frames.
    seen_fraction: float = Field(default=0.5, gt=0, le=1)


class MappingConfig(FrozenConfig):
    """``[mapping]``: the global map from the drone's frames (docs/mapping.md)."""

    enabled: bool = True
    # Where frames come from: the bus (the drone's companion computer, or the simulator), or a
    # video URL (RTSP/UDP from the drone's camera), posed by the [drone] link's telemetry.
    video_url: str | None = None
    # Frames mapped per second of wall time at most (the newest frame is taken; others are skipped).
    max_frame_hz: float = Field(default=5.0, gt=0, le=60)
    # No frame placed for this long (station clock): the map is not growing (GET /api/v1/map says so).
    growing_within_s: float = Field(default=10.0, gt=0)
    # The mosaic's ground resolution, metres per pixel, and its tile size.
    res_m: float = Field(default=0.1, gt=0)
    tile_px: int = Field(default=256, ge=16, le=4096)
    # Tiles kept as float accumulators (1 MiB each at 256²); older ones are kept compressed.
    max_hot_tiles: int = Field(default=64, ge=4)
    # Blended weight per pixel is capped here: the mosaic remembers about this many frames.
    max_weight: float = Field(default=3.0, gt=0)
    # Registration against the mosaic: how far rotation and scale may differ from the pose prior,
    # the confidence below which a frame is rejected, and the largest position correction believed.
    rotation_tol_deg: float = Field(default=5.0, gt=0, le=90)
    scale_tol: float = Field(default=0.06, gt=0, lt=1)
    min_confidence: float = Field(default=0.4, ge=0)
    max_correction_m: float = Field(default=4.0, gt=0)
    # S1's Fourier-Mellin alone, or cross-checked by ORB features + RANSAC with the features as the
    # fallback when the spectral peak is weak (real frames with parallax need it: docs/mapping.md).
    registration: Literal["robust", "fourier_mellin"] = "robust"
    # Below this share of the frame already in the mosaic, a frame is placed by its pose alone.
    min_overlap: float = Field(default=0.3, gt=0, le=1)
    # 1-sigma of the telemetry's horizontal position and yaw at capture (including what the
    # camera's unreported attitude jitter adds), and of one registration against the mosaic.
    # Their ratio sets how strongly each frame is pulled toward its pose (docs/mapping.md).
    pose_std_m: float = Field(default=1.0, gt=0)
    yaw_std_deg: float = Field(default=2.0, gt=0)
    registration_std_px: float = Field(default=0.3, gt=0)
    registration_std_deg: float = Field(default=0.05, gt=0)
    # Unreported camera tilt (vibration, no gimbal), rad: a similarity cannot undo it, and it
    # grows a marker's position error with its distance from the frame's centre.
    attitude_std_rad: float = Field(default=0.003, ge=0)
    # Robots are cut out of the frames in a disc of this many marker sides around their marker, and
    # of robot_radius_m + robot_margin_m around where they report themselves (markers are missed).
    robot_mask_sides: float = Field(default=1.3, gt=0)
    robot_radius_m: float = Field(default=0.35, ge=0)
    robot_margin_m: float = Field(default=0.3, ge=0)
    # Frames taken with more roll or pitch than this (an accelerating multirotor) are not mapped.
    max_tilt_deg: float = Field(default=10.0, gt=0, le=45)
    # Obstacles and occupancy are re-derived from the mosaic at most this often (seconds of frame time).
    layers_period_s: float = Field(default=2.0, ge=0)
    # Douglas–Peucker tolerance for obstacle outlines, metres.
    simplify_tol_m: float = Field(default=0.15, ge=0)
    obstacles: config_model(ObstacleModel) = config_model(ObstacleModel)()
    # S5: the leader's SLAM map matched on this map ties it to the robots' world (docs/slam.md).
    tie: config_model(MapTieParams) = config_model(MapTieParams)()
    occupancy: OccupancyConfig = OccupancyConfig()


class FleetMember(FrozenConfig):
    id: str = Field(pattern=r"^[A-Za-z0-9_\-]+$")
    role: RobotRole
    # The robot carries a lidar: the sensor a leader needs (S4, S7), so it may take the lead
    # when the leader is lost.
    lidar: bool = False


class FleetConfig(FrozenConfig):
    """The robots of the fleet (``[[fleet.robots]]``, each ``id`` and ``role``): only these are
    listed and commanded, with these roles, never the role a robot claims.  Empty: every robot
    that reports is taken with the role it reports (for a bench, not a shared network)."""

    robots: tuple[FleetMember, ...] = ()
    # A robot gone from the bus this long drops out of the live view (its events stay in the log).
    forget_after_s: float = Field(default=60.0, gt=0)

    @model_validator(mode="after")
    def _one_leader(self) -> "FleetConfig":
        ids = [r.id for r in self.robots]
        if len(set(ids)) != len(ids):
            raise ValueError(f"fleet.robots: ids must be unique, got {', '.join(ids)}")
        leaders = [r.id for r in self.robots if r.role is RobotRole.LEADER]
        if self.robots and len(leaders) != 1:
            raise ValueError(f"fleet.robots: exactly one leader, got {len(leaders)} ({', '.join(leaders) or 'none'})")
        return self

    def members(self) -> dict[str, RobotRole] | None:
        """Robot id -> role, or None when the membership is open."""
        return {r.id: r.role for r in self.robots} if self.robots else None

    def with_lidar(self) -> frozenset[str]:
        return frozenset(r.id for r in self.robots if r.lidar)


class RecordingConfig(FrozenConfig):
    """``[recording]``: every mission in an MCAP file (docs/recording.md).

    Files go to ``dir`` (default ``<data_dir>/recordings``), one per mission: a file opens at
    start-up and each time a mission ends, so the station's whole life is on disk, in order."""

    enabled: bool = True
    dir: str | None = None
    # A chunk is written at the latest this often (s): what a SIGKILL can lose.
    flush_s: float = Field(default=1.0, gt=0, le=60)
    # Bounded rates of the heavy channels (Hz; 0: none recorded).
    camera_hz: float = Field(default=0.5, ge=0, le=30)
    mosaic_hz: float = Field(default=0.1, ge=0, le=5)
    pose_hz: float = Field(default=10.0, gt=0, le=100)     # the Foxglove view's robot poses
    # Messages waiting to be written; beyond this the newest are dropped and counted.
    queue: int = Field(default=20000, ge=100)
    # An idle station (no mission under way) starts a new file after this long (s).
    rotate_idle_s: float = Field(default=3600.0, gt=0)
    # The live view over Foxglove's WebSocket protocol (`fleetd --foxglove [PORT]`); None: off.
    foxglove_port: int | None = Field(default=None, ge=0, le=65535)
    foxglove_host: str = "127.0.0.1"

    def path(self, data_dir: Path) -> Path:
        return Path(self.dir).expanduser() if self.dir else data_dir / "recordings"


class StationConfig(FrozenConfig):
    station_id: str = "station"
    # Where the station keeps what must outlive it (the API's users); "~" is expanded.
    data_dir: str = "~/.local/state/fleetd"
    loop_hz: float = Field(default=20.0, gt=0, le=200)
    clock: Literal["sim", "wall"] = "wall"
    planner: str = "straight_line"
    bus: BusConfig = BusConfig()
    api: ApiConfig = ApiConfig()
    map: MapConfig = MapConfig()
    mission: MissionConfig = MissionConfig()
    safety: SafetyConfig = SafetyConfig()
    drone: DroneConfig | None = None
    mapping: MappingConfig = MappingConfig()
    planning: PlanningConfig = PlanningConfig()
    # The leader's lidar SLAM (S4) on the station: docs/slam.md.
    slam: config_model(LeaderSlamParams) = config_model(LeaderSlamParams)()
    fleet: FleetConfig = FleetConfig()
    recording: RecordingConfig = RecordingConfig()

    def data_path(self) -> Path:
        return Path(self.data_dir).expanduser()

    @model_validator(mode="after")
    def _video_needs_drone(self) -> "StationConfig":
        if self.mapping.video_url is not None and self.drone is None:
            raise ValueError("mapping.video_url needs a [drone] link: its telemetry poses the frames")
        return self

    @model_validator(mode="after")
    def _known_planner(self) -> "StationConfig":
        from fleetd.planning import PLANNERS

        if self.planner not in PLANNERS:
            raise ValueError(f"unknown planner {self.planner!r}; known: {', '.join(sorted(PLANNERS))}")
        return self
