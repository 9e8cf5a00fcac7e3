"""The logical level (S13, algorithm layer): the group coordinator automaton as a transition table.

Belongs here: states, inputs, transitions and outputs.  Not here: when inputs fire, what
refusals say or what is recorded (`fleetd.station.coordination`).
"""
from fleetd.coordinator.automaton import (
    TRANSITIONS,
    CoordinatorAutomaton,
    CoordinatorInput,
    CoordinatorState,
    Transition,
    TransitionRefused,
)

LAYER = "algorithm"

__all__ = ["TRANSITIONS", "CoordinatorAutomaton", "CoordinatorInput", "CoordinatorState", "Transition",
           "TransitionRefused"]
