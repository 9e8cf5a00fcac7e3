"""Typed wire messages.

Conventions, the same for every message:

* ``stamp_s`` comes first: seconds on the fleet clock (the simulator's clock in
  simulation, UTC epoch seconds on hardware with NTP-synced boards).
* units are in field names (``x_m``, ``yaw_rad``, ``v_mps``); poses are in the local
  ENU ``world`` frame unless a field says ``frame`` otherwise; yaw is counter-clockwise
  from +x (east).
* ``schema`` is the schema version; a receiver drops a message whose version it does not
  speak (see `agents.wire.codec`).

Small messages travel as JSON; the lidar scan travels as a small JSON header plus a
float32 array (`agents.wire.scan`).
"""
from __future__ import annotations

import enum
import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

SCHEMA_VERSION = 1

Finite = Annotated[float, Field(allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
RobotId = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")]


class WireModel(BaseModel):
    """Base of every message: frozen, unknown fields rejected, NaN/inf rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid", validate_by_name=True, serialize_by_alias=True)

    schema_: int = Field(default=SCHEMA_VERSION, alias="schema")

    @field_validator("schema_")
    @classmethod
    def _known_version(cls, v: int) -> int:
        if v != SCHEMA_VERSION:
            raise ValueError(f"schema version {v} not supported (this build speaks {SCHEMA_VERSION})")
        return v


class AutomatonInput(str, enum.Enum):
    """Inputs of the robot automaton (S13): pause u0, movement u1, transform u2."""

    PAUSE = "pause"
    MOVEMENT = "movement"
    TRANSFORM = "transform"


class RobotAutomatonState(str, enum.Enum):
    """States of the robot automaton (S13): stationary x0, in formation x1, re-forming x2."""

    STATIONARY = "stationary"
    FORMATION = "formation"
    REFORMING = "reforming"


class RobotRole(str, enum.Enum):
    LEADER = "leader"
    FOLLOWER = "follower"


class HaltReason(str, enum.Enum):
    """Why an agent holds its robot at zero velocity regardless of the automaton."""

    NONE = "none"
    NO_COMMAND = "no_command"          # no valid command, or the last one expired
    STATION_LOST = "station_lost"      # no station heartbeat within the timeout
    ESTOP = "estop"                    # a group e-stop is latched
    DRIVER_FAULT = "driver_fault"      # the driver reports a fault (RobotState.fault), or no fresh odometry
    AWAIT_RELEASE = "await_release"    # the station was lost for longer than the latch time: held
                                       # until the operator's next release (GroupCommand.released_at_s)


class Pose2D(BaseModel):
    """A planar pose in the world frame: metres and radians."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    x_m: Finite
    y_m: Finite
    yaw_rad: Finite


class RobotState(WireModel):
    """What an agent reports about its robot, at its loop rate (>= 20 Hz)."""

    kind: Literal["robot_state"] = "robot_state"
    stamp_s: Finite
    robot_id: RobotId
    role: RobotRole
    pose: Pose2D
    v_mps: Finite
    omega_radps: Finite
    # Variances of the fused estimate: x, y in m^2 and yaw in rad^2.
    var_x_m2: NonNegative
    var_y_m2: NonNegative
    var_yaw_rad2: NonNegative
    automaton: RobotAutomatonState
    at_slot: bool = False
    halt: HaltReason = HaltReason.NONE
    # The velocity the agent last sent to its driver.
    cmd_v_mps: Finite = 0.0
    cmd_omega_radps: Finite = 0.0
    last_cmd_seq: int = -1
    dropped_messages: int = 0
    # The ArUco marker (DICT_4X4_50) on the robot's top, so the station can tell it in drone frames.
    marker_id: int | None = Field(default=None, ge=0, le=999)
    # Camera fixes (robot seen from above) fused, and refused by the innovation gate, so far.
    camera_fixes: int = 0
    camera_fixes_refused: int = 0
    # SLAM fixes (the leader's pose from the station's lidar SLAM) fused, and refused, so far.
    slam_fixes: int = 0
    slam_fixes_refused: int = 0
    # Other robots heard within the control law's neighbour range (only a law that reads them, S14).
    neighbours: int = Field(default=0, ge=0)
    # The driver's fault, in its words ("" when none): a device gone, bad data, a vehicle failsafe,
    # someone else took the vehicle.  While set, halt is driver_fault; the station takes the robot
    # out of the group until the operator asks it back (RejoinRequest).
    fault: str = Field(default="", max_length=200)
    # The main battery as the drive reports it (volts, and percent left where it knows); None: not measured.
    battery_v: NonNegative | None = None
    battery_pct: Annotated[float, Field(ge=0.0, le=100.0, allow_inf_nan=False)] | None = None
    # The driver in use (its registered name, e.g. sim, mavlink, parts).
    driver: str = Field(default="", max_length=32)


class SlotCommand(WireModel):
    """Station -> one agent: the automaton input and the slot to hold, valid until ``deadline_s``.

    ``target`` is where the robot must be now; ``v_ref_mps``/``omega_ref_radps`` are the
    slot's own velocity (feed-forward), zero for a stationary target.
    """

    kind: Literal["slot_command"] = "slot_command"
    stamp_s: Finite
    deadline_s: Finite
    seq: int = Field(ge=0)
    # The station session's epoch (chosen at its start): an agent follows the epoch of the
    # heartbeat it hears and refuses commands of any other.
    epoch: int = Field(default=0, ge=0)
    robot_id: RobotId
    mode: AutomatonInput
    target: Pose2D
    v_ref_mps: Finite = 0.0
    omega_ref_radps: Finite = 0.0
    speed_limit_mps: NonNegative = 1.0


class VelocityCommand(WireModel):
    """Body-frame velocity for a driver: forward speed and yaw rate, valid until ``deadline_s``."""

    kind: Literal["velocity_command"] = "velocity_command"
    stamp_s: Finite
    deadline_s: Finite
    robot_id: RobotId
    v_mps: Finite
    omega_radps: Finite
    # A halt: reach zero at the drive's braking limits, not its comfortable acceleration
    # (what a motor board's emergency deceleration is for).
    brake: bool = False


class RejoinRequest(WireModel):
    """Station -> one agent: the operator asks a robot that had a driver fault back into the group;
    its driver takes the device again (`RobotDriver.reclaim`: GUIDED and armed again, ports
    reopened).  Only from the station session the agent follows."""

    kind: Literal["rejoin_request"] = "rejoin_request"
    stamp_s: Finite
    epoch: int = Field(default=0, ge=0)
    robot_id: RobotId


class GroupCommand(WireModel):
    """Station -> every agent of the fleet.  ``estop`` latches until a command with ``estop=False``.

    ``released_at_s`` is when (station clock) the operator last released the group (a start or
    a resume): an agent that lost the station for longer than its latch time stays held until
    it hears a release made after it lost the station, so a frozen or restarted station never
    sets the group moving by itself."""

    kind: Literal["group_command"] = "group_command"
    stamp_s: Finite
    seq: int = Field(ge=0)
    epoch: int = Field(default=0, ge=0)     # an e-stop counts from any epoch, a release only from the current
    estop: bool
    reason: str = Field(default="", max_length=200)
    released_at_s: Finite = 0.0


class StationHeartbeat(WireModel):
    """The station's liveness, published at >= 10 Hz; agents stop their robots without it."""

    kind: Literal["station_heartbeat"] = "station_heartbeat"
    stamp_s: Finite
    station_id: str = Field(min_length=1, max_length=64)
    coordinator_state: str
    seq: int = Field(ge=0)
    # The station session's epoch: a new one (a restarted station) is taken from the heartbeat,
    # which only the station's identity may publish on a secured bus.
    epoch: int = Field(default=0, ge=0)


class Odometry(WireModel):
    """Wheel odometry: the pose integrated from the wheels in the robot's ``odom`` frame.

    The ``odom`` frame starts at the robot's start pose and drifts; only increments
    between two messages carry information.
    """

    kind: Literal["odometry"] = "odometry"
    stamp_s: Finite
    robot_id: RobotId
    x_m: Finite
    y_m: Finite
    yaw_rad: Finite
    v_mps: Finite
    omega_radps: Finite


class GpsFix(WireModel):
    """A position fix converted to the local ENU world frame, with its 1-sigma error."""

    kind: Literal["gps_fix"] = "gps_fix"
    stamp_s: Finite
    robot_id: RobotId
    x_m: Finite
    y_m: Finite
    std_m: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class SensorBatch(WireModel):
    """A simulated robot's odometry and GPS messages of one clock period, oldest first, in one
    message: the simulator sends one a period (with its clock) instead of one per reading, so
    an agent wakes and decodes once a tick (issue 19)."""

    kind: Literal["sensor_batch"] = "sensor_batch"
    stamp_s: Finite
    robot_id: RobotId
    odometry: tuple[Odometry, ...] = ()
    gps: tuple[GpsFix, ...] = ()


class GnssPosition(BaseModel):
    """A GPS fix as the robot got it: local ENU world frame (m), its 1-sigma, and its time (s)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    stamp_s: Finite
    x_m: Finite
    y_m: Finite
    std_m: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class LidarScan(WireModel):
    """A 2D scan in the robot's ``base`` frame: beam k points at angle_min + k*increment."""

    kind: Literal["lidar_scan"] = "lidar_scan"
    stamp_s: Finite
    robot_id: RobotId
    angle_min_rad: Finite
    angle_increment_rad: Finite
    range_max_m: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    # Ranges in metres; a beam with no return holds +inf.  Kept as a tuple so the model stays
    # hashable and frozen; `agents.wire.scan` packs it as float32.
    ranges_m: tuple[float, ...]
    # Set by the agent that forwards the scan to the station (the simulator and drivers leave
    # them out): its fused world pose, and its wheel odometry's pose (in the odometry's own
    # drifting frame, for the SLAM's increments), both at the scan; and the GPS fix it received
    # since the last scan it forwarded, if any (each fix goes once: the SLAM anchors its map with it).
    pose: Pose2D | None = None
    odom: Pose2D | None = None
    gnss: GnssPosition | None = None

    @field_validator("ranges_m")
    @classmethod
    def _no_nan(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        if any(math.isnan(r) or r < 0.0 for r in v):
            raise ValueError("ranges must be >= 0 or +inf, never NaN")
        return v


class SimClock(WireModel):
    """The simulator's clock: simulated seconds, the speed factor it runs at, and the
    simulated time between two clock messages (receivers extrapolate at most that far)."""

    kind: Literal["sim_clock"] = "sim_clock"
    stamp_s: Finite
    # The simulator run's epoch (chosen at its start): a clock of another epoch is a restarted
    # simulator, whose time starts again, not an old message.
    epoch: int = Field(default=0, ge=0)
    speed_factor: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    period_s: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 0.04


class TruthRobot(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    robot_id: RobotId
    pose: Pose2D
    v_mps: Finite
    omega_radps: Finite


class SimTruth(WireModel):
    """Ground truth from the simulator (for tests, metrics and display; never for control)."""

    kind: Literal["sim_truth"] = "sim_truth"
    stamp_s: Finite
    robots: tuple[TruthRobot, ...]
    collisions: int = 0


class CollisionEvent(WireModel):
    """The simulator saw a contact begin: two robots, or a robot and an obstacle."""

    kind: Literal["collision"] = "collision"
    stamp_s: Finite
    a: str
    b: str
    what: Literal["robot", "obstacle", "bounds"]


class CameraFix(WireModel):
    """The robot seen from above in a drone frame: S11's camera measurement, station -> agent.

    World ENU position and heading of the robot's marker at the frame's capture time
    ``stamp_s`` (the agent fuses it against its pose at that instant), with 1-sigma errors.
    """

    kind: Literal["camera_fix"] = "camera_fix"
    stamp_s: Finite
    robot_id: RobotId
    marker_id: int = Field(ge=0, le=999)
    drone_id: RobotId
    frame_seq: int = Field(ge=0)
    x_m: Finite
    y_m: Finite
    std_m: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    yaw_rad: Finite
    yaw_std_rad: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class SlamFix(WireModel):
    """The leader's pose from the station's lidar SLAM (S4), station -> the leader's agent.

    World ENU pose of the robot at the scan's time ``stamp_s`` (the agent fuses it against
    its pose at that instant, like a camera fix), with 1-sigma errors: the scan match's
    precision plus the drift the SLAM may have gathered since its last loop closure.
    """

    kind: Literal["slam_fix"] = "slam_fix"
    stamp_s: Finite
    robot_id: RobotId
    x_m: Finite
    y_m: Finite
    std_m: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    yaw_rad: Finite
    yaw_std_rad: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    keyframes: int = Field(default=0, ge=0)
    loop_closures: int = Field(default=0, ge=0)


class CameraIntrinsics(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    width_px: int = Field(gt=0)
    height_px: int = Field(gt=0)
    fx_px: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    fy_px: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    cx_px: Finite
    cy_px: Finite


class CameraFrameHeader(WireModel):
    """A drone camera frame's header; the image itself follows as JPEG bytes (`agents.wire.frame`).

    ``pose`` is the camera at capture: world ENU position (``z_m`` above the ground) and the
    drone's yaw, roll and pitch, as the companion computer read them from the autopilot.
    """

    kind: Literal["camera_frame"] = "camera_frame"
    stamp_s: Finite
    drone_id: RobotId
    seq: int = Field(ge=0)
    x_m: Finite
    y_m: Finite
    z_m: Finite
    yaw_rad: Finite
    roll_rad: Finite = 0.0
    pitch_rad: Finite = 0.0
    intrinsics: CameraIntrinsics
    encoding: Literal["jpeg"] = "jpeg"
