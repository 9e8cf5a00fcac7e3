"""API request and response models (the API's own types; wire and domain types stay behind it)."""
from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class Point(BaseModel):
    """A point in the local world frame (ENU), metres."""

    model_config = ConfigDict(extra="forbid")
    x_m: FiniteFloat
    y_m: FiniteFloat


class GoalsRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    goals: Annotated[list[Point], Field(min_length=1, max_length=1000)]
    append: bool = Field(default=False, description="add to the queue instead of replacing it")


class PoseOut(BaseModel):
    x_m: float
    y_m: float
    yaw_rad: float


class CameraSightingOut(BaseModel):
    """The robot as last seen from above (its marker in a drone frame): world ENU, 1-sigma errors."""

    x_m: float
    y_m: float
    std_m: float
    yaw_rad: float
    yaw_std_rad: float
    stamp_s: float = Field(description="capture time of the frame")
    drone_id: str
    frame_seq: int


class RobotOut(BaseModel):
    robot_id: str
    online: bool
    role: str | None = None
    pose: PoseOut | None = None
    v_mps: float | None = None
    omega_radps: float | None = None
    var_x_m2: float | None = None
    var_y_m2: float | None = None
    var_yaw_rad2: float | None = None
    automaton: str | None = None
    at_slot: bool | None = None
    halt: str | None = None
    slot_error_m: float | None = None
    slot: Point | None = Field(default=None, description="its formation slot in the world now (while re-forming: "
                                                         "the slot it is re-forming to)")
    stamp_s: float | None = None
    dropped_messages: int | None = None
    marker_id: int | None = None
    camera: CameraSightingOut | None = None
    camera_fixes_fused: int | None = Field(default=None, description="camera fixes the agent fused so far")
    camera_fixes_refused: int | None = Field(default=None, description="... and refused by its innovation gate")
    neighbours: int | None = Field(default=None, description="other robots its control law hears within range (S14)")
    fault: str | None = Field(default=None, description="its driver's fault now, in the driver's words (\"\": none)")
    benched: str | None = Field(default=None, description="the fault that took it out of the group; null: in the "
                                                          "group (POST /robots/{id}/rejoin asks it back)")
    rejoin_asked: bool = Field(default=False, description="the operator asked it back; waiting for its driver")
    driver: str | None = Field(default=None, description="its driver: sim, mavlink, parts")
    battery_v: float | None = None
    battery_pct: float | None = None
    agent_version: str | None = Field(default=None, description="the fleetd version its agent runs (null: not heard yet)")
    version_status: str = Field(default="unknown", description="its build beside the station's: same; differs (a "
                                "warning: it works, deploy the station's version); incompatible (another wire "
                                "schema: refused, out of the group); unknown (no AgentInfo yet)")
    incompatible: str | None = Field(default=None, description="why its build is refused, when it is")


class TransitionOut(BaseModel):
    stamp_s: float
    source: str
    input: str
    target: str
    output: str


class MissionOut(BaseModel):
    state: str
    goals: list[Point]
    current_goal_index: int
    goals_reached: int
    route: list[Point]
    formation: str
    planner: str
    planning_ms: float | None = Field(default=None, description="wall time of the last plan (GET /plan for more)")
    replan_ms: list[float] = Field(default_factory=list,
                                   description="wall time of each re-plan for a blocked route, found or not, oldest first (last 100)")
    transitions: list[TransitionOut] = Field(description="the newest 50 coordinator transitions, oldest first; "
                                                         "page through all with GET /mission/transitions")


class GoalsOut(MissionOut):
    """The mission after ``POST /mission/goals``, with what the request replaced."""

    replaced: list[Point] = Field(default_factory=list,
                                  description="the unreached goals this request replaced (none when appended)")
    message: str = Field(description="what was queued and what it replaced")


class EventOut(BaseModel):
    """One entry of the station's event log (docs/api.md lists each kind's fields)."""

    seq: int = Field(description="the event's number: 1, 2, ... in the order they happened")
    stamp_s: float = Field(description="when, on the fleet clock (simulated or wall), s")
    kind: str = Field(description="what happened, e.g. coordinator_transition, goal_reached, robot_lost")
    level: str = Field(description="info, or warning for refusals, failures and faults")
    summary: str = Field(description="one line for a person")
    data: dict[str, Any] = Field(description="the event's fields; points are [x_m, y_m]")


class EventsOut(BaseModel):
    events: list[EventOut]
    next_after: int = Field(description="pass as ?after= to page on from here")
    first_seq: int = Field(description="the oldest event still held (the log is bounded)")
    last_seq: int = Field(description="the newest event so far (0: none yet)")
    missed: int = Field(description="events after your cursor that were dropped before this read")


class DroneStreamOut(BaseModel):
    message: str
    requested_hz: float
    state: str = Field(description="requested, ok, missing (accepted but not arriving), refused, unsupported, "
                                   "no_answer, not_asked")
    measured_hz: float | None = None
    age_s: float | None = None


class HomeOut(BaseModel):
    x_m: float
    y_m: float
    alt_m: float = Field(description="above the local frame's origin altitude")


class DroneOut(BaseModel):
    link: str
    mode: str | None = None
    armed: bool | None = None
    landed: bool | None = Field(default=None, description="null when unknown (see unavailable.landed)")
    flight: str | None = Field(default=None, description="on_ground, taking_off, in_air, landing or unknown")
    landed_source: str | None = Field(default=None, description="extended_sys_state, or inferred from arming, "
                                                                "height above home and vertical speed")
    position: PoseOut | None = None
    alt_m: float | None = None
    rel_alt_m: float | None = Field(default=None, description="height above home")
    battery_v: float | None = None
    battery_pct: int | None = None
    gps_fix: int | None = Field(default=None, description="GPS_RAW_INT fix type (3 = 3D)")
    satellites: int | None = None
    ekf_flags: int | None = None
    prearm_ok: bool | None = Field(default=None, description="the vehicle's pre-arm checks pass (where reported)")
    home: HomeOut | None = None
    ages_s: dict[str, float] = Field(default_factory=dict, description="seconds since each part of the telemetry "
                                                                        "last arrived")
    unavailable: dict[str, str] = Field(default_factory=dict, description="why a telemetry field is null")
    streams: list[DroneStreamOut] = Field(default_factory=list, description="the telemetry fleetd asked for")
    gcs_failsafe: str | None = Field(default=None, description="the vehicle's FS_GCS_ENABLE: off, or its action")
    behaviour: str
    phase: str = Field(default="", description="waiting_for_vehicle, taking_off, flying, returning, landing, failed")
    progress: str = Field(default="", description="what the behaviour waits for or does, with the vehicle's words")
    reconnects: int = 0
    last_error: str = ""
    footprint_m: list[tuple[float, float]] | None = Field(
        default=None, description="the camera's footprint on the ground (world m), the newest placed frame's corners, "
                                  "while the map grows")


class SurveyRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    area: Annotated[list[Point], Field(min_length=3, max_length=200)]
    alt_m: Annotated[float, Field(gt=1.0, le=120.0)] = 20.0
    side_overlap: Annotated[float, Field(ge=0.0, lt=0.95)] = 0.6
    front_overlap: Annotated[float, Field(ge=0.0, lt=0.95)] = 0.7
    arm_and_takeoff: bool = Field(default=False, description="let fleetd arm and take off if the vehicle is landed")


class EscortRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    arm_and_takeoff: bool = Field(default=False, description="let fleetd arm and take off if the vehicle is landed")


class SurveyOut(BaseModel):
    waypoints: list[Point]
    alt_m: float
    line_spacing_m: float
    trigger_spacing_m: float
    drone: DroneOut


class RecorderOut(BaseModel):
    """The mission recorder (docs/recording.md): whether it writes, where, and what went wrong."""

    enabled: bool
    ok: bool = Field(default=True, description="false: nothing is being written now (see error)")
    path: str | None = Field(default=None, description="the file being written")
    error: str | None = Field(default=None, description="why not: a directory that cannot be written, a full disk")
    files: int = 0
    messages: int = Field(default=0, description="written this session")
    bytes: int = 0
    dropped: int = Field(default=0, description="messages not written (the writer fell behind, or no file)")
    session: str | None = None
    live_port: int | None = Field(default=None, description="the Foxglove live view's WebSocket port (fleetd --foxglove)")
    writer_cpu_s: float = Field(default=0.0, description="CPU time the writer's thread used this session (s)")
    handover_cpu_s: float = Field(default=0.0, description="CPU time handing messages to the writer took the "
                                                           "station's and the bus's threads this session (s)")


class RecordingOut(BaseModel):
    id: str = Field(description="the file's name: GET /api/v1/recordings/{id} downloads it")
    size_bytes: int
    modified_s: float = Field(description="when last written, UTC epoch s")
    finished: bool = Field(description="closed properly; false: being written, or left by a killed fleetd")
    recording: bool = Field(description="the file fleetd is writing now")


class FleetOut(BaseModel):
    fleet: str
    station_id: str
    station_version: str = Field(default="unknown", description="the fleetd version the station runs")
    wire_schema: int = Field(default=1, description="the wire schema the station speaks (agents must speak it too)")
    clock_s: float
    coordinator_state: str
    simulator_online: bool
    robots_online: int
    bounds_m: tuple[float, float, float, float] = Field(description="the area the station plans in: x_min, y_min, "
                                                                    "x_max, y_max (world m)")
    robots: list[RobotOut]
    collisions: int
    bus_dropped: dict[str, int]
    mission: MissionOut
    drone: DroneOut | None = None
    recorder: RecorderOut = RecorderOut(enabled=False)


class StreamOut(FleetOut):
    """A frame of ``WS /api/v1/stream``: the `GET /fleet` body and the events since the last frame."""

    events: list[EventOut] = Field(default_factory=list, description="new events of the log, oldest first")


class ErrorOut(BaseModel):
    error: str = Field(description="a short machine-readable code")
    message: str
    field: str | None = Field(default=None, description="the request field at fault, when one is")
    state: str | None = Field(default=None, description="the coordinator state, for 409")


class MapFramesOut(BaseModel):
    received: int
    seeded: int = Field(description="placed by their pose alone (too little overlap with the mosaic)")
    registered: int = Field(description="placed by registration against the mosaic")
    rejected: int
    rejected_by_reason: dict[str, int]
    markers_seen: int


class MapImageOut(BaseModel):
    width_px: int
    height_px: int
    res_m: float
    px_to_world: list[list[float]] = Field(description="3x3 affine: image pixel (u, v, 1) -> world ENU (x, y, 1)")
    extent_m: tuple[float, float, float, float] = Field(description="x_min, y_min, x_max, y_max of the image")


class OccupancyOut(BaseModel):
    res_m: float
    x0_m: float = Field(description="west edge of column 0")
    y0_m: float = Field(description="south edge of row 0 (the PNG's bottom row)")
    width: int
    height: int
    inflate_m: float
    cells: dict[str, int] = Field(description="counts of unknown, free and occupied cells")


class MapOut(BaseModel):
    available: bool = Field(description="false until the first frame is placed")
    growing: bool = Field(default=False, description="frames are being placed (the drone is there and seeing); "
                                                     "false: the mission goes on on the last map")
    not_growing_because: str | None = None
    restored: bool = Field(default=False, description="the map was taken back from the station's data directory "
                                                      "at start (a restarted fleetd)")
    last_placed_s: float | None = Field(default=None, description="frame time of the newest frame placed")
    stamp_s: float | None = Field(default=None, description="frame time of the current layers")
    version: int
    frames: MapFramesOut
    mosaic: MapImageOut | None = None
    occupancy: OccupancyOut | None = None
    obstacles: int = 0
    tiles: int
    hot_tiles: int = Field(description="tiles held as float accumulators; the others are compressed")
    memory_bytes: int
    georef_offset_m: tuple[float, float] = Field(description="plane -> world translation fitted from telemetry")
    georef_frames: int
    frame_ms_mean: float = Field(description="processing time per frame (registration, markers, blending)")
    frame_ms_max: float
    layers_ms: float = Field(description="time of the last obstacles + occupancy update")


class SimilarityOut(BaseModel):
    theta_deg: float = Field(description="rotation, counter-clockwise")
    scale: float
    tx_m: float
    ty_m: float


class MapTransformOut(BaseModel):
    """The drone map's tie to the robots' world (S5): world = scale · R(theta) · survey + (tx, ty)."""

    enabled: bool = Field(description="mapping.tie.enabled")
    tied: bool = Field(description="whether any match has tied the map yet (else the tie is the identity)")
    transform: SimilarityOut = Field(description="survey (the drone's telemetry frame) -> world, in use now")
    confidence: float | None = Field(default=None, description="S5's confidence of the last match that answered, 0..1")
    pairs: int | None = Field(default=None, description="corner pairs behind it")
    stamp_s: float | None = Field(default=None, description="frame time of the last attempt")
    last_tied: bool | None = Field(default=None, description="whether the last attempt answered")
    last_reason: str = Field(default="", description="why the last attempt was refused")
    ties: int = 0
    refusals: int = 0
    georef_offset_m: tuple[float, float] = Field(description="plane -> survey translation fitted from telemetry")


class ObstacleOut(BaseModel):
    id: int
    polygon_m: list[tuple[float, float]]
    area_m2: float


class ObstaclesOut(BaseModel):
    stamp_s: float | None
    obstacles: list[ObstacleOut]


class KnownObstacleOut(BaseModel):
    name: str
    polygon_m: list[tuple[float, float]]


class KnownMapOut(BaseModel):
    bounds_m: tuple[float, float, float, float] = Field(description="the area the station plans in (world m)")
    obstacles: list[KnownObstacleOut] = Field(description="the obstacles the station was told of beforehand (map.obstacles)")


class PlanOut(BaseModel):
    planner: str
    stamp_s: float | None = Field(default=None, description="fleet-clock time of the last plan")
    goal: Point | None = None
    route: list[Point] = Field(default_factory=list, description="waypoints after the leader's position")
    route_length_m: float | None = None
    planning_ms: float | None = Field(default=None, description="wall time of the last plan")
    expansions: int | None = Field(default=None, description="nodes the grid search expanded")
    plans: int = Field(description="plans made in this mission so far")
    replans: int = Field(default=0, description="of which re-plans because the lidar or the drone map blocked the route")
    replan_ms_max: float | None = None
    error: str | None = Field(default=None, description="why the last plan failed (the group holds)")


class FormationShapeOut(BaseModel):
    name: str
    description: str
    slots: list[Point] = Field(description="offsets in the leader's frame (x forward, y left), the leader's first")
    width_m: float = Field(description="extent across the direction of travel (slot centres)")
    left_m: float = Field(description="how far the slot centres reach left of the leader's line")
    right_m: float = Field(description="how far the slot centres reach right of the leader's line")
    length_m: float = Field(description="extent along the direction of travel")
    symmetry_order: int = Field(description="rotations and reflections that map the slots onto themselves")
    symmetry_order_moving: int = Field(description="of those, the ones that keep the direction of travel")
    configurations: int = Field(description="distinct robot-to-slot configurations up to the symmetry (Pólya)")
    configurations_moving: int = Field(description="the same up to the symmetries that keep the direction of travel")
    configurations_leader_fixed: int = Field(
        description="placements of the leader among interchangeable followers, up to those symmetries")
    arrangements: int = Field(description="all robot-to-slot arrangements (n!)")


class FormationsOut(BaseModel):
    current: str
    auto: bool = Field(description="whether the station chooses the shape from the free width ahead")
    free_width_m: float | None = Field(default=None, description="the narrowest free width it last saw ahead")
    free_left_m: float | None = Field(default=None, description="the least room it last saw left of the route")
    free_right_m: float | None = Field(default=None, description="the least room it last saw right of the route")
    state: str = Field(description="the coordinator's state")
    group_size: int
    spacing_m: float
    shapes: list[FormationShapeOut]


class FormationChoice(BaseModel):
    name: str = Field(description="a shape of GET /formations, or \"auto\" to let the station choose")

    @field_validator("name")
    @classmethod
    def _known(cls, name: str) -> str:
        from fleetd.formation.shapes import SHAPES

        if name != "auto" and name not in SHAPES:
            raise ValueError(f"unknown formation {name!r}; known: auto, {', '.join(SHAPES)}")
        return name
