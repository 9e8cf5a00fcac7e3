"""The logical level (S13): the group coordinator automaton."""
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
