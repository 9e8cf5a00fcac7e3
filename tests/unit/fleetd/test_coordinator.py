import itertools

import pytest

from agents.logic.automaton import RobotInput as U
from fleetd.coordinator import TRANSITIONS, CoordinatorAutomaton, TransitionRefused
from fleetd.coordinator import CoordinatorInput as Z
from fleetd.coordinator import CoordinatorState as X
from fleetd.coordinator.automaton import STATE_OUTPUT

EXPECTED = [
    (X.INITIAL, Z.MOVEMENT, X.REFORM, U.TRANSFORM),
    (X.INITIAL, Z.WAIT, X.INITIAL, U.PAUSE),
    (X.REFORM, Z.SUCCESS_P, X.KEEP_FORMATION, U.MOVEMENT),
    (X.REFORM, Z.TRANSFORMATION, X.REFORM, U.TRANSFORM),
    (X.REFORM, Z.PAUSE_P, X.STOP, U.PAUSE),
    (X.REFORM, Z.WAIT, X.INITIAL, U.PAUSE),
    (X.KEEP_FORMATION, Z.TRANSFORMATION, X.REFORM, U.TRANSFORM),
    (X.KEEP_FORMATION, Z.PAUSE_P, X.STOP, U.PAUSE),
    (X.KEEP_FORMATION, Z.SUCCESS_M, X.INITIAL, U.PAUSE),
    (X.KEEP_FORMATION, Z.WAIT, X.INITIAL, U.PAUSE),
    (X.STOP, Z.MOVEMENT, X.REFORM, U.TRANSFORM),
    (X.STOP, Z.WAIT, X.INITIAL, U.PAUSE),
]


@pytest.mark.parametrize("source,inp,target,output", EXPECTED, ids=lambda v: getattr(v, "value", v))
def test_each_transition(source, inp, target, output):
    a = CoordinatorAutomaton()
    a.state = source
    t = a.fire(inp, 1.5)
    assert (t.source, t.input, t.target, t.output, t.stamp_s) == (source, inp, target, output, 1.5)
    assert a.state is target and a.output is output


def test_the_table_is_exactly_the_documented_one():
    assert {(s, i): (t, o) for s, i, t, o in EXPECTED} == TRANSITIONS


@pytest.mark.parametrize("state,inp", [(s, i) for s, i in itertools.product(X, Z) if (s, i) not in TRANSITIONS])
def test_unlisted_inputs_are_refused_and_say_what_is_allowed(state, inp):
    a = CoordinatorAutomaton()
    a.state = state
    with pytest.raises(TransitionRefused) as err:
        a.fire(inp, 0.0)
    assert a.state is state
    assert state.value in str(err.value) and "allowed" in str(err.value)


def test_wait_reaches_initial_from_every_state():
    for s in X:
        assert TRANSITIONS[(s, Z.WAIT)][0] is X.INITIAL


def test_robots_never_move_while_stopped_or_initial():
    assert STATE_OUTPUT[X.STOP] is U.PAUSE and STATE_OUTPUT[X.INITIAL] is U.PAUSE
    for (s, _), (t, out) in TRANSITIONS.items():
        assert out is STATE_OUTPUT[t]
