"""The agent component (component layer): `Agent`, stepped with ``now`` and the driver's
readings, wire messages in and out, no I/O.

Belongs here: the state a robot board keeps between ticks and the wiring of the algorithms
(fusion, automaton, watchdog, control laws).  Not here: the bus, threads, clocks (the
runtime, `agents.runtime`) or the algorithms themselves.
"""
from agents.agent.agent import Agent

LAYER = "component"

__all__ = ["Agent"]
