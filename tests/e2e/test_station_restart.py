"""Issue 13 part 6: fleetd restarts mid-mission.  It had come back with state `initial`, no goals
and no transitions.  Now it restores the mission from its data directory and holds the group in
`stop`; the agents, held after losing the station for long (`await_release`), stay still until
the operator resumes; then the group finishes the mission."""
import json
import signal
import sqlite3
import urllib.request

import pytest

from tests.conftest import wait_for
from tests.e2e.conftest import MISSION_TIMEOUT_S, mission_wait_s

pytestmark = pytest.mark.e2e


@pytest.mark.timeout(MISSION_TIMEOUT_S)
def test_a_restarted_fleetd_restores_the_mission_and_waits_for_the_operator(stack, observer):
    stack.wait_online(timeout_s=60)
    stack.start_mission()
    wait_for(lambda: stack.request("GET", "/mission")[1]["state"] == "keep_formation", 60,
             "the group to move off in formation", poll_s=0.2)
    _, before = stack.request("GET", "/mission")
    stack.kill("fleetd", signal.SIGKILL)
    stack.start(["fleetd"])
    stack.wait_online(timeout_s=60)

    _, after = stack.request("GET", "/mission")
    assert after["state"] == "stop" and after["goals"] == before["goals"]
    assert after["current_goal_index"] == before["current_goal_index"]
    _, events = stack.request("GET", "/events?kind=mission_restored")
    assert events["events"], "the restore says so"
    ids = [r.id for r in stack.scenario.robots]

    # held: nobody moves before the operator's resume, although fleetd is back and commanding
    stamp = observer.latest_truth().stamp_s
    wait_for(lambda: observer.latest_truth().stamp_s > stamp + 2.0, 30, "two seconds")
    with observer.lock:
        later = [t for t in observer.truth if t.stamp_s > stamp]
    assert all(abs(r.v_mps) < 1e-6 for t in later for r in t.robots), "a robot moved before the resume"

    status, body = stack.request("POST", "/mission/resume")
    assert status == 200, body

    def finished():
        _, fleet = stack.request("GET", "/fleet")
        return fleet["coordinator_state"] == "initial" and fleet["mission"]["goals_reached"] == len(before["goals"])
    wait_for(finished, mission_wait_s(stack), "the mission to finish", poll_s=0.5)
    assert not observer.collisions and all(observer.states.get(r) for r in ids)


def kept_map_frames(stack) -> int:
    """Frames in the drone map as fleetd last wrote it to its data directory (read-only, beside it)."""
    path = stack.run_dir / "data" / "mission.sqlite"
    if not path.exists():
        return 0
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        row = db.execute("SELECT state FROM map_state").fetchone()
    except sqlite3.OperationalError:       # fleetd has not made the table yet
        row = None
    finally:
        db.close()
    if row is None:
        return 0
    stats = json.loads(row[0])["builder"]["stats"]
    return stats["seeded"] + stats["registered"]


@pytest.mark.with_drone
def test_a_restarted_fleetd_serves_the_drone_map_it_had(stack):
    """Killed while the drone maps, fleetd comes back with the mosaic it had kept, before any new
    frame: the same frames, tiles and obstacles, and says the map was restored."""
    stack.wait_online(timeout_s=60)
    wait_for(lambda: stack.request("GET", "/drone")[1].get("link") == "connected", 30, "the drone's link", poll_s=0.3)
    status, body = stack.request("POST", "/drone/escort", {"arm_and_takeoff": True})
    assert status == 202, body                     # from the ground: the take-off is under way
    wait_for(lambda: kept_map_frames(stack) >= 5, 180, "five frames in the map fleetd keeps", poll_s=0.5)
    kept = kept_map_frames(stack)
    stack.kill("fleetd", signal.SIGKILL)
    stack.start(["fleetd"])
    stack.wait_online(timeout_s=60)
    _, after = stack.request("GET", "/map")
    assert after["available"] and after["restored"], after
    assert after["frames"]["seeded"] + after["frames"]["registered"] >= kept
    assert after["tiles"] > 0 and after["mosaic"]["width_px"] > 0
    req = urllib.request.Request(stack.api + "/map/mosaic.png", headers={"Authorization": f"Bearer {stack.token}"})
    with urllib.request.urlopen(req, timeout=10) as resp:
        assert resp.status == 200 and resp.read(8) == b"\x89PNG\r\n\x1a\n"


def test_a_restarted_simulator_freezes_nobody(stack, observer):
    """A simulator restart (its clock back at 0) had frozen the whole stack for good, the API still
    showing keep_formation.  Its clock carries an epoch now: the agents and fleetd take the new
    time, the robots (back at their start poses) hold, fleetd pauses the mission and says why,
    and the operator's resume sets the group going again."""
    stack.wait_online(timeout_s=60)
    stack.start_mission()
    wait_for(lambda: stack.request("GET", "/mission")[1]["state"] == "keep_formation", 60,
             "the group to move off in formation", poll_s=0.2)
    stack.kill("sim", signal.SIGTERM)
    stack.start(["sim"])

    def paused():
        _, fleet = stack.request("GET", "/fleet")
        return fleet["coordinator_state"] == "stop" and fleet["clock_s"] < 60 and fleet
    fleet = wait_for(paused, 60, "fleetd on the new clock, the mission paused", poll_s=0.3)
    clock = fleet["clock_s"]
    wait_for(lambda: stack.request("GET", "/fleet")[1]["clock_s"] > clock + 2.0, 30, "the clock to run on")
    _, held = stack.request("GET", "/events?kind=group_held")
    assert held["events"], "the pause says why"
    status, body = stack.request("POST", "/mission/resume")
    assert status == 200, body
    ids = [r.id for r in stack.scenario.robots]

    def going():
        with observer.lock:
            return all(observer.states.get(r) and observer.states[r][-1].halt.value == "none" for r in ids)
    wait_for(going, 60, "every robot released and commanded")
    t = observer.latest_truth().stamp_s
    wait_for(lambda: any(abs(r.v_mps) > 0.05 for r in observer.latest_truth().robots), 60, "the group to move again")
    # and the new clock runs on (a robot may have been moving already in the truth read at t)
    wait_for(lambda: observer.latest_truth().stamp_s > t + 1.0, 30, "the simulator's clock to run on")
