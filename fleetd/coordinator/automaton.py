"""The group coordinator of S13: a multi-input automaton, as an explicit transition table.

States: initial x0 (all robots still), keep formation x1, re-form x2, stop x3.
Inputs: from the control centre ``wait`` z_a0, ``movement`` z_a1, ``transformation`` z_a2,
``pause_p`` z_a3; from the robots ``success_m`` z_a4 (movement done: the leader is at the
last goal and every robot holds its slot) and ``success_p`` z_a5 (positioning done: every
robot reached its new slot).  Output: the robot input u0 pause / u1 movement / u2
transform sent to every robot's automaton.

Our reading of the seed's Fig. 9b: a start (movement from x0) and a resume (movement from
x3) both go through re-forming, so the group always sets off in formation; ``wait`` aborts
from any state back to x0.  Inputs a state does not list are refused.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from agents.logic.automaton import RobotInput as U


class CoordinatorState(str, Enum):
    INITIAL = "initial"
    KEEP_FORMATION = "keep_formation"
    REFORM = "reform"
    STOP = "stop"


class CoordinatorInput(str, Enum):
    WAIT = "wait"
    MOVEMENT = "movement"
    TRANSFORMATION = "transformation"
    PAUSE_P = "pause_p"
    SUCCESS_M = "success_m"
    SUCCESS_P = "success_p"


X, Z = CoordinatorState, CoordinatorInput

TRANSITIONS: dict[tuple[CoordinatorState, CoordinatorInput], tuple[CoordinatorState, U]] = {
    (X.INITIAL, Z.WAIT): (X.INITIAL, U.PAUSE),
    (X.INITIAL, Z.MOVEMENT): (X.REFORM, U.TRANSFORM),
    (X.REFORM, Z.SUCCESS_P): (X.KEEP_FORMATION, U.MOVEMENT),
    (X.REFORM, Z.TRANSFORMATION): (X.REFORM, U.TRANSFORM),
    (X.REFORM, Z.PAUSE_P): (X.STOP, U.PAUSE),
    (X.REFORM, Z.WAIT): (X.INITIAL, U.PAUSE),
    (X.KEEP_FORMATION, Z.TRANSFORMATION): (X.REFORM, U.TRANSFORM),
    (X.KEEP_FORMATION, Z.PAUSE_P): (X.STOP, U.PAUSE),
    (X.KEEP_FORMATION, Z.SUCCESS_M): (X.INITIAL, U.PAUSE),
    (X.KEEP_FORMATION, Z.WAIT): (X.INITIAL, U.PAUSE),
    (X.STOP, Z.MOVEMENT): (X.REFORM, U.TRANSFORM),
    (X.STOP, Z.WAIT): (X.INITIAL, U.PAUSE),
}

# The robot input each state keeps sending (the output of the transition that entered it).
STATE_OUTPUT: dict[CoordinatorState, U] = {
    X.INITIAL: U.PAUSE, X.REFORM: U.TRANSFORM, X.KEEP_FORMATION: U.MOVEMENT, X.STOP: U.PAUSE,
}


class TransitionRefused(Exception):
    def __init__(self, state: CoordinatorState, inp: CoordinatorInput):
        allowed = sorted(i.value for (s, i) in TRANSITIONS if s is state)
        super().__init__(f"'{inp.value}' is not allowed in state '{state.value}' (allowed: {', '.join(allowed)})")
        self.state = state
        self.input = inp
        self.allowed = allowed


@dataclass(frozen=True)
class Transition:
    stamp_s: float
    source: CoordinatorState
    input: CoordinatorInput
    target: CoordinatorState
    output: U


class CoordinatorAutomaton:
    def __init__(self) -> None:
        self.state = CoordinatorState.INITIAL

    @property
    def output(self) -> U:
        return STATE_OUTPUT[self.state]

    def allows(self, inp: CoordinatorInput) -> bool:
        return (self.state, inp) in TRANSITIONS

    def fire(self, inp: CoordinatorInput, stamp_s: float) -> Transition:
        try:
            target, output = TRANSITIONS[(self.state, inp)]
        except KeyError:
            raise TransitionRefused(self.state, inp) from None
        t = Transition(stamp_s, self.state, inp, target, output)
        self.state = target
        return t
