"""`Coordination`: the group coordinator automaton of S13 as the station runs it.

It fires the automaton's inputs, records every transition, and refuses a control-centre
command the current state does not allow with `CommandRefused` (the API's 409), naming the
states where it is allowed.  The automaton itself, a transition table, is
`fleetd.coordinator`.
"""
from __future__ import annotations

from agents.wire.messages import AutomatonInput
from fleetd.coordinator import TRANSITIONS, CoordinatorAutomaton, CoordinatorInput, CoordinatorState, Transition
from fleetd.station.events import CoordinatorTransition, EventLog


class CommandRefused(Exception):
    """A control-centre command the coordinator's state (or the mission) does not allow now."""

    def __init__(self, command: str, state: CoordinatorState, why: str):
        super().__init__(f"cannot {command}: {why} (coordinator state '{state.value}')")
        self.command = command
        self.state = state
        self.why = why


class Coordination:
    def __init__(self, events: EventLog) -> None:
        self.automaton = CoordinatorAutomaton()
        self._events = events

    @property
    def state(self) -> CoordinatorState:
        return self.automaton.state

    @property
    def robot_input(self) -> AutomatonInput:
        """What every robot's automaton is told in this state (pause, movement, transform)."""
        return AutomatonInput(self.automaton.output.value)

    def fire(self, inp: CoordinatorInput, now: float) -> Transition:
        t = self.automaton.fire(inp, now)
        self._events.record(CoordinatorTransition(t.source.value, t.input.value, t.target.value, t.output.value), now)
        return t

    def restore(self, state: CoordinatorState, now: float) -> None:
        """Put the automaton in ``state`` without a transition (a restarted station carrying on)."""
        self.automaton.state = state

    def require(self, command: str, inp: CoordinatorInput) -> None:
        """Refuse ``command`` unless the state takes ``inp``."""
        if not self.automaton.allows(inp):
            states = sorted(s.value for s in CoordinatorState if (s, inp) in TRANSITIONS)
            raise CommandRefused(command, self.state, f"'{inp.value}' is allowed only in " + ", ".join(states))
