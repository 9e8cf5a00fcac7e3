"""An agent process dies mid-mission: fleetd marks its robot offline, the robot stops (its
motor board's command deadline passes), and the rest of the group finishes the mission."""
import signal

import pytest

from tests.conftest import wait_for

pytestmark = pytest.mark.e2e


def test_the_group_goes_on_without_a_lost_robot(stack, observer):
    stack.wait_online(timeout_s=60)
    stack.start_mission()
    wait_for(lambda: stack.request("GET", "/mission")[1]["state"] == "keep_formation", 60,
             "the group to move off in formation", poll_s=0.2)
    stack.kill("r4", signal.SIGKILL)

    wait_for(lambda: stack.request("GET", "/robots/r4")[1]["online"] is False, 20, "fleetd to mark r4 offline",
             poll_s=0.2)

    def finished():
        _, fleet = stack.request("GET", "/fleet")
        return fleet["coordinator_state"] == "initial" and fleet["mission"]["goals_reached"] == 2 and fleet
    fleet = wait_for(finished, stack.scenario.scenario.time_limit_s / stack.speed + 60,
                     "the three remaining robots to finish", poll_s=0.5)
    assert [r["robot_id"] for r in fleet["robots"] if r["online"]] == ["r1", "r2", "r3"]
    truth = observer.latest_truth()
    r4 = next(r for r in truth.robots if r.robot_id == "r4")
    assert r4.v_mps == 0.0
    assert truth.collisions == 0 and not observer.collisions
