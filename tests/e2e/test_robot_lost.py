"""An agent process dies mid-mission: fleetd marks its robot offline, the robot stops (its
motor board's command deadline passes), and the rest of the group finishes the mission."""
import math
import signal

import pytest

from fleetd.formation.wedge import wedge_offsets
from tests.conftest import wait_for
from tests.e2e.conftest import MISSION_TIMEOUT_S, mission_wait_s

pytestmark = pytest.mark.e2e


@pytest.mark.timeout(MISSION_TIMEOUT_S)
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
    fleet = wait_for(finished, mission_wait_s(stack),
                     "the three remaining robots to finish", poll_s=0.5)
    assert [r["robot_id"] for r in fleet["robots"] if r["online"]] == ["r1", "r2", "r3"]
    truth = observer.latest_truth()
    r4 = next(r for r in truth.robots if r.robot_id == "r4")
    assert r4.v_mps == 0.0
    assert truth.collisions == 0 and not observer.collisions
    # and they re-formed as a group of three: the followers in the wedge-of-3's slots round the
    # leader (on ground truth, in the leader's frame, either follower in either slot)
    poses = {r.robot_id: r.pose for r in truth.robots}
    lead = poses["r1"]
    c, s_ = math.cos(lead.yaw_rad), math.sin(lead.yaw_rad)
    offsets = sorted(((poses[f].x_m - lead.x_m) * c + (poses[f].y_m - lead.y_m) * s_,
                      -(poses[f].x_m - lead.x_m) * s_ + (poses[f].y_m - lead.y_m) * c) for f in ("r2", "r3"))
    slots = sorted(map(tuple, wedge_offsets(2, stack.scenario.mission.spacing_m)))
    offsets.sort(key=lambda o: o[1])
    slots.sort(key=lambda o: o[1])
    for (ox, oy), (sx, sy) in zip(offsets, slots):
        assert math.hypot(ox - sx, oy - sy) < 0.6, (offsets, slots)


def test_a_lost_leader_with_nobody_to_take_the_lead_stops_the_group_and_says_why(stack, observer):
    """Issue 13 part 9: in the default scenario only the leader carries a lidar; killed under way,
    no robot can lead: fleetd pauses the mission, says why, and the followers hold."""
    stack.wait_online(timeout_s=60)
    stack.start_mission()
    wait_for(lambda: stack.request("GET", "/mission")[1]["state"] == "keep_formation", 60,
             "the group to move off in formation", poll_s=0.2)
    stack.kill("r1", signal.SIGKILL)

    def paused():
        _, events = stack.request("GET", "/events?kind=leader_lost")
        return stack.request("GET", "/mission")[1]["state"] == "stop" and events["events"]
    events = wait_for(paused, 30, "fleetd to pause the mission for the lost leader", poll_s=0.2)
    assert "lidar" in events[0]["summary"]
    stamp = observer.latest_truth().stamp_s
    wait_for(lambda: observer.latest_truth().stamp_s > stamp + 3.0, 30, "three seconds")
    moving = [r.robot_id for r in observer.latest_truth().robots if r.robot_id != "r1" and abs(r.v_mps) > 1e-3]
    assert not moving, f"{moving} still moving with the mission paused"
    assert not observer.collisions
