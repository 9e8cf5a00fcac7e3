"""S16 with real processes: the leader passes A..E and re-plans round the boulder it sees with its lidar.

The same scenario as the in-process test (tests/scenarios), here over Zenoh: the leader agent
forwards its scans, fleetd's station puts them in its lidar layer and re-plans, and the
leader tracks the new trajectory with its DWA on."""
import pytest

from tests.conftest import wait_for
from tests.e2e.conftest import E2E_SPEED, Observer, start_stack

pytestmark = pytest.mark.e2e


# The scenario's limit is in simulated time (the in-process run is held to it: tests/scenarios).
# Here, on a busy machine, the robots halt whenever the station's heartbeat is late (at four times
# real time, 42 ms of wall time), and the trajectory's clock waits for them: the mission takes
# longer in simulated time too, so it is held to twice the limit; the wall clock only bounds a
# hang.
TIME_LIMIT_S = 420.0
WALL_LIMIT_S = 6 * TIME_LIMIT_S / E2E_SPEED + 120


@pytest.mark.timeout(int(WALL_LIMIT_S) + 120)
def test_waypoints_a_to_e_with_a_re_plan(tmp_path):
    stack = start_stack("waypoints_ae", tmp_path)
    obs = Observer(stack)
    try:
        stack.wait_online(timeout_s=60)
        body = stack.start_mission()
        assert len(body["goals"]) == 5
        assert stack.scenario.scenario.time_limit_s <= TIME_LIMIT_S
        time_limit_s = 2 * stack.scenario.scenario.time_limit_s

        def done():
            _, fleet = stack.request("GET", "/fleet")
            if fleet["mission"]["goals_reached"] == 5 and fleet["coordinator_state"] == "initial":
                return fleet
            assert fleet["clock_s"] <= time_limit_s, \
                f"{fleet['mission']['goals_reached']} of 5 goals at {fleet['clock_s']:.0f} s simulated (limit {time_limit_s} s)"
            return None
        fleet = wait_for(done, WALL_LIMIT_S, "goals A..E reached", poll_s=1.0)
        _, plan = stack.request("GET", "/plan")
        assert plan["planner"] == "jump_point" and plan["replans"] >= 1, plan
        assert plan["replan_ms_max"] is not None and plan["error"] is None
        _, mission = stack.request("GET", "/mission")
        assert len(mission["replan_ms"]) == plan["replans"] and max(mission["replan_ms"]) == \
            pytest.approx(plan["replan_ms_max"], abs=1e-3)
        with obs.lock:
            collisions = list(obs.collisions)
        assert fleet["collisions"] == 0, f"collisions: {collisions}"
        truth = obs.latest_truth()
        assert truth is not None and truth.collisions == 0
    finally:
        obs.close()
        stack.stop()
