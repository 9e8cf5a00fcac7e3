"""The station's inputs, taped: every call that can change a `Station`, with its fleet-clock time.

A `TapedStation` is a `Station` that hands each input to a ``tape`` callable before acting on
it: ``tape(kind, now, args)``, called under the runtime's lock, so the tape's order is the
order the station saw.  `encode_input` turns an input into JSON (floats exact: a replay's
times and values are the recorded ones bit for bit), `apply_input` feeds one back into a
station.  Together they are what `fleetd replay` runs: a fresh station fed the same inputs
in the same order takes the same decisions.

Inputs are robot states and scans, agents' builds, presence, collisions, the drone map's
layers and S5 ties, the operator's commands, the clock's resets, the mission restored at
start-up, the moment the planner's background-built tables came into use, and each `step`.  Queries (``slam_map``, ``camera_fixes``) change nothing and are
not taped.
"""
from __future__ import annotations

import base64
from typing import Callable

import numpy as np

from agents.wire.agent_info import AgentInfo
from agents.wire.codec import decode
from agents.wire.messages import LidarScan, RobotState
from fleetd.config import StationConfig
from fleetd.mapping.map_matching import Similarity2D
from fleetd.mapping.map_tie import TieOutcome
from fleetd.mapping.world_map import GoalRejected
from fleetd.station import Station
from fleetd.station.coordination import CommandRefused

Tape = Callable[[str, float, tuple], None]
# Operator commands a station may refuse (and records as refused): a replay refuses them too.
REFUSALS = (CommandRefused, GoalRejected, ValueError)
OPERATOR_INPUTS = ("set_goals", "start", "pause", "resume", "stop", "rejoin", "set_formation")
INPUT_KINDS = ("robot_state", "scan", "agent_info", "presence", "collision", "map_layers", "map_tie",
               "clock_reset", "planning_tables", "restore", "step", *OPERATOR_INPUTS)
# Inputs that may be taped as the bus message they came in (``{"wire": bytes}``, see `apply_input`).
WIRE_MODELS = {"robot_state": RobotState, "agent_info": AgentInfo, "scan": LidarScan}


def whole_ns(t_s: float) -> float:
    """``t_s`` on whole nanoseconds: what a recording's log time (integer ns) gives back exactly."""
    return round(t_s * 1e9) / 1e9


class TapedStation(Station):
    """A `Station` whose every input is also handed to ``tape`` (see the module's docstring).

    It takes each input's time on whole nanoseconds (`whole_ns`), so the time is exactly the
    recording's log time of the input: a recorded run differs from an unrecorded one by those
    fractions of a nanosecond, and its replay from the recording by nothing."""

    def __init__(self, cfg: StationConfig, tape: Tape, **kwargs):
        super().__init__(cfg, **kwargs)
        self.tape = tape

    def on_robot_state(self, state: RobotState, now: float) -> None:
        now = whole_ns(now)
        self.tape("robot_state", now, (state,))
        super().on_robot_state(state, now)

    def on_scan(self, scan: LidarScan, now: float):
        now = whole_ns(now)
        self.tape("scan", now, (scan,))
        return super().on_scan(scan, now)

    def on_agent_info(self, info: AgentInfo, now: float) -> None:
        now = whole_ns(now)
        self.tape("agent_info", now, (info,))
        super().on_agent_info(info, now)

    def on_presence(self, robot_id: str, online: bool, now: float) -> None:
        now = whole_ns(now)
        self.tape("presence", now, (robot_id, online))
        super().on_presence(robot_id, online, now)

    def on_collision(self, a: str, b: str, what: str, now: float) -> None:
        now = whole_ns(now)
        self.tape("collision", now, (a, b, what))
        super().on_collision(a, b, what, now)

    def on_map_layers(self, obstacles_m: list, version: int, frames_used: int, now: float) -> None:
        obstacles = [np.array(p, float) for p in obstacles_m]     # a copy: the tape is written later
        now = whole_ns(now)
        self.tape("map_layers", now, (obstacles, version, frames_used))
        super().on_map_layers(obstacles, version, frames_used, now)

    def on_map_tie(self, outcome: TieOutcome, now: float) -> None:
        now = whole_ns(now)
        self.tape("map_tie", now, (outcome,))
        super().on_map_tie(outcome, now)

    def on_clock_reset(self, now: float) -> None:
        now = whole_ns(now)
        self.tape("clock_reset", now, ())
        super().on_clock_reset(now)

    def on_planning_tables(self, now: float) -> None:
        now = whole_ns(now)
        self.tape("planning_tables", now, ())
        super().on_planning_tables(now)

    def restore(self, snap: dict, now: float) -> None:
        now = whole_ns(now)
        self.tape("restore", now, (snap,))
        super().restore(snap, now)

    def step(self, now: float):
        now = whole_ns(now)
        self.tape("step", now, ())
        return super().step(now)

    def set_goals(self, goals, append: bool = False, now: float | None = None):
        now = whole_ns(self.now if now is None else now)
        self.tape("set_goals", now, ([tuple(map(float, g)) for g in goals], append))
        return super().set_goals(goals, append, now)

    def start(self, now: float) -> None:
        now = whole_ns(now)
        self.tape("start", now, ())
        super().start(now)

    def pause(self, now: float) -> None:
        now = whole_ns(now)
        self.tape("pause", now, ())
        super().pause(now)

    def resume(self, now: float) -> None:
        now = whole_ns(now)
        self.tape("resume", now, ())
        super().resume(now)

    def stop(self, now: float) -> None:
        now = whole_ns(now)
        self.tape("stop", now, ())
        super().stop(now)

    def rejoin(self, robot_id: str, now: float) -> None:
        now = whole_ns(now)
        self.tape("rejoin", now, (robot_id,))
        super().rejoin(robot_id, now)

    def set_formation(self, name: str, now: float) -> None:
        now = whole_ns(now)
        self.tape("set_formation", now, (name,))
        super().set_formation(name, now)


def _f64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a, "<f8").tobytes()).decode()


def _unf64(s: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(s), "<f8").copy()


def encode_input(kind: str, args: tuple) -> dict:
    """One input's arguments as a JSON-able dict (exact: floats survive JSON's repr, arrays as float64)."""
    if kind == "robot_state" or kind == "agent_info":
        return {"msg": args[0].model_dump(mode="json", by_alias=True)}
    if kind == "scan":
        scan: LidarScan = args[0]
        header = scan.model_dump(mode="json", by_alias=True, exclude={"ranges_m"})
        return {"header": header, "ranges_f64": _f64(np.asarray(scan.ranges_m, float))}
    if kind == "presence":
        return {"robot_id": args[0], "online": bool(args[1])}
    if kind == "collision":
        return {"a": args[0], "b": args[1], "what": args[2]}
    if kind == "map_layers":
        obstacles, version, frames_used = args
        return {"obstacles": [{"n": len(p), "xy_f64": _f64(p)} for p in obstacles], "version": int(version),
                "frames_used": int(frames_used)}
    if kind == "map_tie":
        o: TieOutcome = args[0]
        t = o.tie
        return {"stamp_s": o.stamp_s, "tied": o.tied, "tie": [t.theta_rad, t.tx_m, t.ty_m, t.scale],
                "confidence": o.confidence, "pairs": o.pairs, "correction_m": o.correction_m, "reason": o.reason}
    if kind == "restore":
        return {"snapshot": args[0]}
    if kind == "set_goals":
        return {"goals": [list(g) for g in args[0]], "append": bool(args[1])}
    if kind == "rejoin":
        return {"robot_id": args[0]}
    if kind == "set_formation":
        return {"name": args[0]}
    if kind in INPUT_KINDS:
        return {}
    raise ValueError(f"unknown station input {kind!r}; known: {', '.join(INPUT_KINDS)}")


def apply_input(station: Station, kind: str, now: float, p: dict):
    """Feed one taped input into ``station`` (``p``: `encode_input`'s dict, or ``{"wire": bytes}``
    for one of `WIRE_MODELS` taped as it came over the bus); returns what the call returned (a step's output,
    a scan's SLAM fix), None for an operator command the station refused (as it did when taped)."""
    if "wire" in p:             # a bus message as it came: robot states, builds, scans
        msg = decode(p["wire"], WIRE_MODELS[kind])
        if kind == "robot_state":
            return station.on_robot_state(msg, now)
        return station.on_scan(msg, now) if kind == "scan" else station.on_agent_info(msg, now)
    if kind == "robot_state":
        return station.on_robot_state(RobotState.model_validate(p["msg"]), now)
    if kind == "scan":
        ranges = tuple(_unf64(p["ranges_f64"]).tolist())
        return station.on_scan(LidarScan.model_validate({**p["header"], "ranges_m": ranges}), now)
    if kind == "agent_info":
        return station.on_agent_info(AgentInfo.model_validate(p["msg"]), now)
    if kind == "presence":
        return station.on_presence(p["robot_id"], p["online"], now)
    if kind == "collision":
        return station.on_collision(p["a"], p["b"], p["what"], now)
    if kind == "map_layers":
        obstacles = [_unf64(o["xy_f64"]).reshape(o["n"], 2) for o in p["obstacles"]]
        return station.on_map_layers(obstacles, p["version"], p["frames_used"], now)
    if kind == "map_tie":
        theta, tx, ty, scale = p["tie"]
        outcome = TieOutcome(p["stamp_s"], p["tied"], Similarity2D(theta, tx, ty, scale), p["confidence"],
                             p["pairs"], p["correction_m"], p["reason"])
        return station.on_map_tie(outcome, now)
    if kind == "clock_reset":
        return station.on_clock_reset(now)
    if kind == "planning_tables":
        return station.on_planning_tables(now)
    if kind == "restore":
        return station.restore(p["snapshot"], now)
    if kind == "step":
        return station.step(now)
    try:
        if kind == "set_goals":
            return station.set_goals([tuple(g) for g in p["goals"]], p["append"], now)
        if kind == "rejoin":
            return station.rejoin(p["robot_id"], now)
        if kind == "set_formation":
            return station.set_formation(p["name"], now)
        if kind in ("start", "pause", "resume", "stop"):
            return getattr(station, kind)(now)
    except REFUSALS:
        return None
    raise ValueError(f"unknown station input {kind!r}; known: {', '.join(INPUT_KINDS)}")
