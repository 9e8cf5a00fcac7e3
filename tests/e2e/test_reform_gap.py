"""S16 re-forming with real processes: the wedge meets a gap narrower than itself, fleetd re-forms
the group into a column before it, and back into the wedge past it, driven through the API."""
import threading

import pytest

from tests.conftest import wait_for
from tests.e2e.conftest import MISSION_TIMEOUT_S, Observer, mission_wait_s, start_stack

pytestmark = pytest.mark.e2e


# Half the other e2e runs' speed: the agents stop when the station is silent for 0.5 s of
# simulated time, which at 4x is 125 ms of wall time, and on a loaded 2-core machine the
# station's process was starved that long often enough to stop the group again and again.
SPEED = 2.0


@pytest.mark.timeout(MISSION_TIMEOUT_S)
def test_reform_gap_through_the_api(tmp_path):
    stack = start_stack("reform_gap", tmp_path, speed=SPEED)
    obs = Observer(stack)
    shapes_seen: list[str] = []
    stop = threading.Event()

    def watch_formations():
        while not stop.is_set():
            try:
                _, body = stack.request("GET", "/formations")
                if not shapes_seen or shapes_seen[-1] != body["current"]:
                    shapes_seen.append(body["current"])
            except OSError:
                pass
            stop.wait(0.25)

    watcher = threading.Thread(target=watch_formations, daemon=True)
    try:
        stack.wait_online(timeout_s=60)
        _, formations = stack.request("GET", "/formations")
        assert formations["auto"] is True and formations["current"] == "wedge"
        watcher.start()
        stack.start_mission()
        limit = mission_wait_s(stack)

        def done():
            _, fleet = stack.request("GET", "/fleet")
            return fleet["mission"]["goals_reached"] == 1 and fleet["coordinator_state"] == "initial" and fleet
        fleet = wait_for(done, limit, "the goal beyond the gap", poll_s=1.0)
        stop.set()
        watcher.join(5)
        assert shapes_seen == ["wedge", "column", "wedge"], shapes_seen
        inputs = [t["input"] for t in fleet["mission"]["transitions"]]
        assert inputs.count("transformation") == 2 and inputs[-1] == "success_m", inputs
        assert fleet["collisions"] == 0
        truth = obs.latest_truth()
        assert truth is not None and truth.collisions == 0
        # the followers' formation-keeping law (S14) heard its neighbours over the bus
        with obs.lock:
            heard = {rid: max(s.neighbours for s in states) for rid, states in obs.states.items()}
        assert all(heard.get(rid, 0) >= 1 for rid in ("r2", "r3", "r4")) and heard.get("r1") == 0, heard
    finally:
        stop.set()
        obs.close()
        stack.stop()
