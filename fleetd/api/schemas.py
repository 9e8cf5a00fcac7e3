"""API request and response models (the API's own types; wire and domain types stay behind it)."""
from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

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
    stamp_s: float | None = None
    dropped_messages: int | None = None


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
    transitions: list[TransitionOut]


class DroneOut(BaseModel):
    link: str
    mode: str | None = None
    armed: bool | None = None
    landed: bool | None = None
    position: PoseOut | None = None
    alt_m: float | None = None
    battery_v: float | None = None
    battery_pct: int | None = None
    behaviour: str
    reconnects: int = 0
    last_error: str = ""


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


class FleetOut(BaseModel):
    fleet: str
    station_id: str
    clock_s: float
    coordinator_state: str
    simulator_online: bool
    robots_online: int
    robots: list[RobotOut]
    collisions: int
    bus_dropped: dict[str, int]
    mission: MissionOut
    drone: DroneOut | None = None


class ErrorOut(BaseModel):
    error: str = Field(description="a short machine-readable code")
    message: str
    field: str | None = Field(default=None, description="the request field at fault, when one is")
    state: str | None = Field(default=None, description="the coordinator state, for 409")
