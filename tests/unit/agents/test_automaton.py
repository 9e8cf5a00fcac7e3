import itertools

from agents.logic.automaton import OUTPUT, TRANSITIONS, ControlLaw, RobotAutomaton
from agents.logic.automaton import RobotInput as U
from agents.logic.automaton import RobotMode as X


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


def test_the_logic_alphabet_is_the_wire_alphabet():
    """The agent maps wire <-> logic by value: both enums must name the same members."""
    from agents.logic.watchdog import HaltReason
    from agents.wire import messages as wire

    for logic, on_wire in ((U, wire.AutomatonInput), (X, wire.RobotAutomatonState), (HaltReason, wire.HaltReason)):
        assert [m.value for m in logic] == [m.value for m in on_wire]
