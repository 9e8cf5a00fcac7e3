import pytest

from agents.wire.messages import AutomatonInput
from fleetd.coordinator import CoordinatorInput as CI
from fleetd.coordinator import CoordinatorState as CS
from fleetd.station.coordination import CommandRefused, Coordination
from fleetd.station.events import CoordinatorTransition, EventLog


def test_transitions_are_recorded_with_what_the_robots_are_told():
    log = EventLog()
    c = Coordination(log)
    assert c.robot_input is AutomatonInput.PAUSE
    c.fire(CI.MOVEMENT, 1.0)
    assert c.state is CS.REFORM and c.robot_input is AutomatonInput.TRANSFORM
    c.fire(CI.SUCCESS_P, 2.0)
    assert [(e.stamp_s, e.event) for e in log.of(CoordinatorTransition)] == [
        (1.0, CoordinatorTransition("initial", "movement", "reform", "transform")),
        (2.0, CoordinatorTransition("reform", "success_p", "keep_formation", "movement"))]


def test_a_command_the_state_refuses_names_where_it_is_allowed():
    c = Coordination(EventLog())
    with pytest.raises(CommandRefused) as err:
        c.require("pause", CI.PAUSE_P)
    assert err.value.state is CS.INITIAL
    assert "allowed only in keep_formation, reform" in str(err.value) and "'initial'" in str(err.value)
    c.fire(CI.MOVEMENT, 0.0)
    c.require("pause", CI.PAUSE_P)   # allowed now
