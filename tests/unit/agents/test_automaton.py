import itertools

from agents.automaton import OUTPUT, TRANSITIONS, ControlLaw, RobotAutomaton
from agents.wire.messages import AutomatonInput as U
from agents.wire.messages import RobotAutomatonState as X


def test_table_is_total():
    assert set(TRANSITIONS) == set(itertools.product(X, U))


def test_each_input_selects_its_state_and_law():
    expected = {U.PAUSE: (X.STATIONARY, ControlLaw.HOLD), U.MOVEMENT: (X.FORMATION, ControlLaw.TRACK),
                U.TRANSFORM: (X.REFORMING, ControlLaw.REFORM)}
    for start, u in itertools.product(X, U):
        a = RobotAutomaton(start)
        changed = a.apply(u)
        assert (a.state, a.law) == expected[u]
        assert changed == (start is not expected[u][0])


def test_every_state_has_an_output():
    assert set(OUTPUT) == set(X)
