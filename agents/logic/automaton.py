"""The robot's Moore machine of S13, as an explicit transition table.

Inputs U = {pause u0, movement u1, transform u2}; states X = {stationary x0, moving in
formation x1, re-forming x2}.  The output (Moore) is the control law the state selects:
hold (zero velocity), formation tracking, or re-forming.  The success signals
(success_p when a re-forming robot reaches its slot, success_m when a moving robot holds
its slot) are computed by the agent from the state and the slot error and reported in
`RobotState.at_slot`; the coordinator turns them into its own inputs.
"""
from __future__ import annotations

from enum import Enum


class RobotInput(str, Enum):
    """The automaton's inputs (S13): pause u0, movement u1, transform u2.  The coordinator sends
    them; on the wire they are `agents.wire.messages.AutomatonInput`, with the same values."""

    PAUSE = "pause"
    MOVEMENT = "movement"
    TRANSFORM = "transform"


class RobotMode(str, Enum):
    """The automaton's states (S13): stationary x0, in formation x1, re-forming x2 (on the wire:
    `agents.wire.messages.RobotAutomatonState`, with the same values)."""

    STATIONARY = "stationary"
    FORMATION = "formation"
    REFORMING = "reforming"


U, X = RobotInput, RobotMode


class ControlLaw(str, Enum):
    HOLD = "hold"
    TRACK = "track"
    REFORM = "reform"


TRANSITIONS: dict[tuple[X, U], X] = {
    (X.STATIONARY, U.PAUSE): X.STATIONARY,
    (X.STATIONARY, U.MOVEMENT): X.FORMATION,
    (X.STATIONARY, U.TRANSFORM): X.REFORMING,
    (X.FORMATION, U.PAUSE): X.STATIONARY,
    (X.FORMATION, U.MOVEMENT): X.FORMATION,
    (X.FORMATION, U.TRANSFORM): X.REFORMING,
    (X.REFORMING, U.PAUSE): X.STATIONARY,
    (X.REFORMING, U.MOVEMENT): X.FORMATION,
    (X.REFORMING, U.TRANSFORM): X.REFORMING,
}

OUTPUT: dict[X, ControlLaw] = {
    X.STATIONARY: ControlLaw.HOLD,
    X.FORMATION: ControlLaw.TRACK,
    X.REFORMING: ControlLaw.REFORM,
}


class RobotAutomaton:
    """Holds the state; `apply` returns True when the state changed."""

    def __init__(self, state: X = X.STATIONARY):
        self.state = state

    def apply(self, u: U) -> bool:
        nxt = TRANSITIONS[(self.state, u)]
        changed = nxt is not self.state
        self.state = nxt
        return changed

    def apply_pause(self) -> bool:
        return self.apply(U.PAUSE)

    @property
    def law(self) -> ControlLaw:
        return OUTPUT[self.state]
