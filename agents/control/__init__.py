"""Control laws of the agent (algorithm layer): pure functions from the estimated pose and a
reference to (v, omega).

Every law implements `agents.control.law.Controller`; the agent picks one by the
automaton's output (track / re-form) from the names in its config, through `REGISTRY`.
Belongs here: the laws (S8, S14, slot pursuit) and the leader's dynamic window (S7).  Not
here: where the reference comes from (the station's commands, mapped by the agent).
"""
from agents.control import slot_pursuit  # noqa: F401  (registers "slot_pursuit")
from agents.control import tactical  # noqa: F401  (registers "tactical_reform" and "tactical_keep")
from agents.control import tracking  # noqa: F401  (registers "s8_lyapunov" and "kanayama")
from agents.control.law import (
    REGISTRY,
    Controller,
    MotionLimits,
    SlotReference,
    make_controller,
    uses_neighbours,
)

LAYER = "algorithm"

__all__ = ["REGISTRY", "Controller", "MotionLimits", "SlotReference", "make_controller", "uses_neighbours"]
