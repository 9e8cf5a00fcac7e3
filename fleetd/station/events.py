"""The station's event log: every decision and every refusal, typed, stamped with the fleet clock.

Each kind of event is a frozen dataclass below, named for what happened; its ``kind`` is the
name the API and the recorder use, ``summary()`` the line a person reads (the runtime logs
it).  `EventLog` numbers the events from 1 and keeps the newest ``capacity``: a reader keeps a
cursor (the last ``seq`` it saw) and asks for what came ``after`` it, and learns from
``first_seq`` whether older events it never saw were dropped.

Who records what: the station's concerns record their own decisions (`fleetd.station`); the
runtime records what reaches it from outside the station (drone mode changes, map updates,
collisions reported by the simulator).  Points are world ENU metres; times are seconds of
the fleet clock (simulated or wall).
"""
from __future__ import annotations

import dataclasses
import heapq
from collections import Counter, deque
from dataclasses import dataclass
from typing import ClassVar

Point = tuple[float, float]


def _pt(p: Point | None) -> str:
    return "-" if p is None else f"({p[0]:.2f}, {p[1]:.2f})"


def goals_text(n: int, appended: bool, replaced: int) -> str:
    """What queuing ``n`` goals did, in words: appended, queued, or queued replacing unreached ones."""
    if appended:
        return f"{n} goal(s) appended"
    return f"{n} goal(s) queued" + (f", replacing {replaced} unreached" if replaced else "")


@dataclass(frozen=True)
class Event:
    """Base of every event kind."""

    kind: ClassVar[str] = "event"
    level: ClassVar[str] = "info"      # "warning" for refusals, failures and faults

    def summary(self) -> str:
        return self.kind

    def data(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class CoordinatorTransition(Event):
    """The group coordinator (S13) took a transition; ``output`` is what every robot is told now."""

    kind: ClassVar[str] = "coordinator_transition"
    source: str
    input: str
    target: str
    output: str

    def summary(self) -> str:
        return f"coordinator {self.source} --{self.input}--> {self.target} (robots: {self.output})"


@dataclass(frozen=True)
class OperatorCommand(Event):
    """A control-centre command (start, pause, resume, stop, goals, formation) and its result."""

    kind: ClassVar[str] = "operator_command"
    command: str
    accepted: bool
    detail: str            # what it did, or why it was refused
    state: str             # the coordinator's state after it

    @property
    def level(self) -> str:   # type: ignore[override]
        return "info" if self.accepted else "warning"

    def summary(self) -> str:
        return f"operator {self.command}: {'done' if self.accepted else 'refused'}: {self.detail}"


@dataclass(frozen=True)
class GoalsAdded(Event):
    """Goals queued; ``replaced`` the goals not yet reached that they replaced (empty when appended)."""

    kind: ClassVar[str] = "goals_added"
    goals: tuple[Point, ...]
    appended: bool
    replaced: tuple[Point, ...]

    def summary(self) -> str:
        return goals_text(len(self.goals), self.appended, len(self.replaced)) + ": " + \
            ", ".join(_pt(g) for g in self.goals[:5])


@dataclass(frozen=True)
class GoalRefused(Event):
    kind: ClassVar[str] = "goal_refused"
    level: ClassVar[str] = "warning"
    index: int
    goal: Point
    reason: str

    def summary(self) -> str:
        return f"goal {self.index} {_pt(self.goal)} refused: {self.reason}"


@dataclass(frozen=True)
class GoalReached(Event):
    kind: ClassVar[str] = "goal_reached"
    index: int
    goal: Point
    remaining: int

    def summary(self) -> str:
        return f"goal {self.index} {_pt(self.goal)} reached; {self.remaining} to go"


@dataclass(frozen=True)
class RoutePlanned(Event):
    """A route for the leader; ``reason`` says why it was planned (new goal, route blocked, retry)."""

    kind: ClassVar[str] = "route_planned"
    goal: Point
    planner: str
    reason: str
    replan: bool
    waypoints: int
    length_m: float
    planning_ms: float | None
    expansions: int | None

    def summary(self) -> str:
        ms = "" if self.planning_ms is None else f" in {self.planning_ms:.1f} ms"
        return (f"{'re-planned' if self.replan else 'planned'} to {_pt(self.goal)} ({self.reason}): "
                f"{self.waypoints} waypoints, {self.length_m:.1f} m, {self.planner}{ms}")


@dataclass(frozen=True)
class PlanFailed(Event):
    """No route to the goal: the group holds and the station retries."""

    kind: ClassVar[str] = "plan_failed"
    level: ClassVar[str] = "warning"
    goal: Point
    planner: str
    reason: str
    error: str

    def summary(self) -> str:
        return f"no route to {_pt(self.goal)} ({self.reason}): {self.error}"


@dataclass(frozen=True)
class PlanningTablesReady(Event):
    """The map grid's precomputed tables, built beside the loop since the grid was made (the
    landmarks' heuristic, the jump table: docs/planning.md), are read by every plan from now on;
    the plain search served until now.  With ``error`` the build failed and the plain search serves on."""

    kind: ClassVar[str] = "planning_tables"
    rows: int
    cols: int
    landmarks: int
    jump_table: bool
    build_ms: float | None
    error: str | None = None

    @property
    def level(self) -> str:       # type: ignore[override]
        return "warning" if self.error else "info"

    def summary(self) -> str:
        if self.error:
            return f"planning tables of the {self.rows} x {self.cols} grid failed: {self.error}; the plain search serves"
        parts = [f"{self.landmarks} landmarks"] + (["the jump table"] if self.jump_table else [])
        return f"planning tables of the {self.rows} x {self.cols} grid in use: {' and '.join(parts)}, built in " \
               f"{self.build_ms:.0f} ms"


@dataclass(frozen=True)
class ReformStalled(Event):
    """A re-form ended with ``robot_ids`` short of their slots: none had come nearer for ``stall_s``
    (a slot behind an obstacle, a robot boxed in); keeping formation takes them the rest of the way."""

    kind: ClassVar[str] = "reform_stalled"
    level: ClassVar[str] = "warning"
    robot_ids: tuple[str, ...]
    stall_s: float

    def summary(self) -> str:
        return (f"re-form ended with {', '.join(self.robot_ids)} short of the slot: no progress for "
                f"{self.stall_s:g} s; the group moves on")


@dataclass(frozen=True)
class TurnReform(Event):
    """A goal reached, the way on turns by ``turn_deg`` (more than ``mission.reform_turn_deg``): the
    group re-forms round the leader facing goal ``index`` before it moves on."""

    kind: ClassVar[str] = "turn_reform"
    index: int
    goal: tuple[float, float]
    turn_deg: float

    def summary(self) -> str:
        return f"the way to goal {self.index} {_pt(self.goal)} turns {self.turn_deg:.0f} deg: the group re-forms first"


@dataclass(frozen=True)
class FormationChosen(Event):
    """The group's shape changed; ``by`` is "operator" or "auto" (the room the choice saw, m)."""

    kind: ClassVar[str] = "formation_chosen"
    shape: str
    previous: str
    by: str
    free_left_m: float | None = None
    free_right_m: float | None = None

    def summary(self) -> str:
        room = "" if self.free_left_m is None else \
            f" (room left {self.free_left_m:.1f} m, right {self.free_right_m:.1f} m)"
        return f"formation {self.previous} -> {self.shape} by {self.by}{room}"


@dataclass(frozen=True)
class RobotsAssigned(Event):
    """Followers assigned to the shape's slots (S10); ``slots``: (robot id, dx, dy) in the leader's frame."""

    kind: ClassVar[str] = "robots_assigned"
    shape: str
    slots: tuple[tuple[str, float, float], ...]

    def summary(self) -> str:
        return f"{self.shape}: " + ", ".join(f"{rid}->({dx:.1f}, {dy:.1f})" for rid, dx, dy in self.slots)


@dataclass(frozen=True)
class RobotJoined(Event):
    kind: ClassVar[str] = "robot_joined"
    robot_id: str

    def summary(self) -> str:
        return f"robot {self.robot_id} online"


@dataclass(frozen=True)
class RobotRefused(Event):
    kind: ClassVar[str] = "robot_refused"
    level: ClassVar[str] = "warning"
    robot_id: str

    def summary(self) -> str:
        return f"robot {self.robot_id} is not in the fleet's config (fleet.robots): refused, not listed"


@dataclass(frozen=True)
class RobotLost(Event):
    kind: ClassVar[str] = "robot_lost"
    level: ClassVar[str] = "warning"
    robot_id: str

    def summary(self) -> str:
        return f"robot {self.robot_id} lost (offline)"


@dataclass(frozen=True)
class RobotBack(Event):
    kind: ClassVar[str] = "robot_back"
    robot_id: str
    away_s: float

    def summary(self) -> str:
        return f"robot {self.robot_id} back after {self.away_s:.1f} s"


@dataclass(frozen=True)
class WatchdogStop(Event):
    """A robot reports it holds itself at zero velocity (its watchdog, an e-stop, a driver fault)."""

    kind: ClassVar[str] = "watchdog_stop"
    level: ClassVar[str] = "warning"
    robot_id: str
    reason: str

    def summary(self) -> str:
        return f"robot {self.robot_id} stopped itself: {self.reason}"


@dataclass(frozen=True)
class WatchdogClear(Event):
    kind: ClassVar[str] = "watchdog_clear"
    robot_id: str
    was: str

    def summary(self) -> str:
        return f"robot {self.robot_id} moving again (was {self.was})"


@dataclass(frozen=True)
class MissionRestored(Event):
    """fleetd started again and found the mission it had: restored, held in ``stop``."""

    kind: ClassVar[str] = "mission_restored"
    level: ClassVar[str] = "warning"
    goals: int
    goal_index: int
    was: str

    def summary(self) -> str:
        return (f"mission restored after a restart: goal {self.goal_index + 1} of {self.goals}, it was {self.was}; "
                "the group holds: POST /api/v1/mission/resume to go on")


@dataclass(frozen=True)
class LeaderHandedOver(Event):
    """The leader was lost under way: another robot with a lidar leads; the group re-forms round it."""

    kind: ClassVar[str] = "leader_handed_over"
    level: ClassVar[str] = "warning"
    lost: str
    leader: str

    def summary(self) -> str:
        return f"leader {self.lost} lost: {self.leader} (it has a lidar) leads now; the group re-forms round it"


@dataclass(frozen=True)
class LeaderLost(Event):
    """The leader was lost under way and no robot online can lead: the group holds."""

    kind: ClassVar[str] = "leader_lost"
    level: ClassVar[str] = "warning"
    lost: str
    why: str

    def summary(self) -> str:
        return f"leader {self.lost} lost: {self.why}; the mission is paused (resume once a leader is back)"


@dataclass(frozen=True)
class GroupHeld(Event):
    """Robots lost the station for longer than their latch time and hold until the operator's
    release: the station pauses the mission (``stop``) so that a resume sets them going."""

    kind: ClassVar[str] = "group_held"
    level: ClassVar[str] = "warning"
    robot_ids: tuple[str, ...]

    def summary(self) -> str:
        return (f"robot(s) {', '.join(self.robot_ids)} lost the station and hold until released: "
                "mission paused, POST /api/v1/mission/resume to go on")


@dataclass(frozen=True)
class EStop(Event):
    kind: ClassVar[str] = "estop"
    engaged: bool
    reason: str

    @property
    def level(self) -> str:   # type: ignore[override]
        return "warning" if self.engaged else "info"

    def summary(self) -> str:
        return f"e-stop {'engaged' if self.engaged else 'released'}: {self.reason}"


@dataclass(frozen=True)
class MapUpdated(Event):
    """The drone map's layers were re-derived (obstacles, occupancy)."""

    kind: ClassVar[str] = "map_updated"
    version: int
    obstacles: int
    frames: int

    def summary(self) -> str:
        return f"map v{self.version}: {self.obstacles} obstacles from {self.frames} frames"


@dataclass(frozen=True)
class MapTied(Event):
    """S5 matched the leader's SLAM map on the drone map: the drone map's tie (survey -> world) is
    now ``theta_deg``, ``scale``, (``tx_m``, ``ty_m``); the correction moved it ``correction_m``."""

    kind: ClassVar[str] = "map_tied"
    confidence: float
    pairs: int
    correction_m: float
    theta_deg: float
    scale: float
    tx_m: float
    ty_m: float

    def summary(self) -> str:
        return (f"drone map tied to the SLAM map (confidence {self.confidence:.2f}, {self.pairs} pairs): moved "
                f"{self.correction_m:.2f} m; tie {self.theta_deg:+.2f} deg, x{self.scale:.3f}, "
                f"({self.tx_m:+.2f}, {self.ty_m:+.2f}) m")


@dataclass(frozen=True)
class MapTieRefused(Event):
    """S5 did not answer (or its answer was not believed): the tie is kept."""

    kind: ClassVar[str] = "map_tie_refused"
    reason: str

    def summary(self) -> str:
        return f"drone map not tied this time: {self.reason}"


@dataclass(frozen=True)
class CollisionReported(Event):
    """The simulator reports a contact beginning: robot ``a`` with ``b``, a robot or an obstacle
    (``what``: "robot", "obstacle" or "bounds", the world's edge)."""

    kind: ClassVar[str] = "collision"
    level: ClassVar[str] = "warning"
    a: str
    b: str
    what: str

    def summary(self) -> str:
        if self.what == "robot":
            return f"collision: robots {self.a} and {self.b} touched"
        if self.what == "obstacle":
            return f"collision: robot {self.a} hit obstacle {self.b}"
        return f"collision: robot {self.a} hit the world's edge"


from fleetd.station.robot_fault_events import RejoinRefused, RobotFaulted, RobotRejoined  # noqa: E402,F401
from fleetd.station.robot_version_events import RobotIncompatible, RobotVersionDiffers  # noqa: E402,F401
from fleetd.station.drone_events import (  # noqa: E402  (the drone's kinds, registered with the rest)
    DroneBehaviourFailed,
    DroneModeChanged,
    DroneProgress,
    DroneTelemetryProblem,
)

EVENT_KINDS: dict[str, type[Event]] = {cls.kind: cls for cls in Event.__subclasses__()}


@dataclass(frozen=True)
class Logged:
    """An event as the log holds it: its number and when it happened (fleet clock, s)."""

    seq: int
    stamp_s: float
    event: Event


class EventLog:
    """A bounded log of events, numbered from 1; readers page it with a cursor.

    Besides the log itself (the newest ``capacity`` events), the newest ``capacity`` of each
    kind are kept apart for `of`: a chatty kind cannot push the rare ones (transitions, goals)
    out of the views that list them."""

    def __init__(self, capacity: int = 10000):
        self.capacity = capacity
        self._events: deque[Logged] = deque(maxlen=capacity)
        self._by_kind: dict[str, deque[Logged]] = {}
        self.last_seq = 0
        self.counts: Counter[str] = Counter()      # events of each kind ever recorded

    def record(self, event: Event, stamp_s: float) -> Logged:
        self.last_seq += 1
        logged = Logged(self.last_seq, stamp_s, event)
        self._events.append(logged)
        self._by_kind.setdefault(event.kind, deque(maxlen=self.capacity)).append(logged)
        self.counts[event.kind] += 1
        return logged

    @property
    def first_seq(self) -> int:
        """The oldest ``seq`` still held (``last_seq + 1`` when empty)."""
        return self._events[0].seq if self._events else self.last_seq + 1

    def after(self, seq: int, limit: int | None = None, kinds: set[str] | None = None) -> list[Logged]:
        """The events numbered above ``seq``, oldest first, at most ``limit``, of ``kinds`` if given."""
        out: list[Logged] = []
        if seq >= self.last_seq:
            return out
        start = max(0, seq + 1 - self.first_seq)   # numbers are consecutive: index straight in
        for k in range(start, len(self._events)):
            logged = self._events[k]
            if kinds is None or logged.event.kind in kinds:
                out.append(logged)
                if limit is not None and len(out) >= limit:
                    break
        return out

    def of(self, *types: type[Event]) -> list[Logged]:
        """The newest ``capacity`` events of each of these types, oldest first."""
        kept = [self._by_kind.get(t.kind, ()) for t in types]
        return list(kept[0]) if len(kept) == 1 else list(heapq.merge(*kept, key=lambda e: e.seq))
