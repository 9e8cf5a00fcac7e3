"""Kill or freeze fleetd mid-mission (issue 13 parts 6 and 7).

Killed: every agent halts its robot, and every robot is at rest (on the simulator's ground
truth) within the agents' ``watchdog.standstill_s`` of the kill.  Frozen for longer than the
agents' ``watchdog.latch_after_s``: when fleetd comes back the robots stay held, the mission is
paused and says why, and only the operator's resume sets the group going.

Both run at real time (speed factor 1): the budget is in simulated seconds, and at four times
real time a busy machine's scheduling delays would count four times in it."""
import math
import signal
import time

import pytest

from agents.config import AgentConfig
from tests.conftest import wait_for
from tests.e2e.conftest import Observer, start_stack

pytestmark = pytest.mark.e2e

TRUTH_PERIOD_S = 0.04      # the simulator's ground truth comes at 25 Hz


@pytest.fixture
def real_time(tmp_path):
    s = start_stack("default", tmp_path, speed=1.0)
    obs = Observer(s)
    yield s, obs
    obs.close()
    s.stop()


def _under_way(stack, observer):
    stack.wait_online(timeout_s=60)
    stack.start_mission()

    def moving():
        t = observer.latest_truth()
        return t is not None and all(abs(r.v_mps) > 0.3 for r in t.robots if r.robot_id == stack.scenario.leader.id)
    wait_for(moving, 90, "the leader to be under way", poll_s=0.05)


def test_killing_fleetd_brings_every_robot_to_rest_within_the_standstill_time(real_time):
    stack, observer = real_time
    _under_way(stack, observer)
    # The newest agent state stamp before the kill: never later than the kill itself, and at
    # most a loop period (plus delivery) earlier, so the times measured below are upper bounds.
    with observer.lock:
        kill_t = max(states[-1].stamp_s for states in observer.states.values())
        speeds = {r.robot_id: r.v_mps for r in observer.truth[-1].robots}
    stack.kill("fleetd", signal.SIGKILL)
    ids = [r.id for r in stack.scenario.robots]

    def all_halted():
        with observer.lock:
            last = {rid: observer.states[rid][-1] for rid in ids if observer.states.get(rid)}
        return len(last) == len(ids) and all(s.halt.value == "station_lost" and s.cmd_v_mps == 0.0
                                             for s in last.values())
    wait_for(all_halted, 30, "every agent to report station_lost")

    def at_rest(t):
        return all(abs(r.v_mps) < 1e-6 and abs(r.omega_radps) < 1e-6 for r in t.robots)
    wait_for(lambda: (t := observer.latest_truth()) and t.stamp_s > kill_t + 1.0 and at_rest(t), 30, "every robot at rest")
    with observer.lock:
        truths = [t for t in observer.truth if t.stamp_s > kill_t]
    cfg = AgentConfig()
    # what the measurement adds: kill_t is up to an agent loop period before the kill, and the
    # first ground truth at rest up to one truth period after the robot stopped
    resolution = TRUTH_PERIOD_S + 1.0 / cfg.loop_hz
    for rid in ids:
        rest = next(t.stamp_s for t in truths if all(abs(r.v_mps) < 1e-6 and abs(r.omega_radps) < 1e-6
                                                    for r in t.robots if r.robot_id == rid))
        print(f"{rid} at {speeds[rid]:.2f} m/s: at rest {rest - kill_t:.3f} s after the kill")
        assert rest - kill_t <= cfg.watchdog.standstill_s + resolution, f"{rid} at rest {rest - kill_t:.3f} s after the kill"
    first_rest = next(t.stamp_s for t in truths if at_rest(t))
    print(f"all at rest {first_rest - kill_t:.3f} s after the kill")
    assert not observer.collisions and math.isfinite(first_rest)


def test_a_frozen_fleetd_does_not_set_the_group_going_by_itself(real_time):
    stack, observer = real_time
    _under_way(stack, observer)
    ids = [r.id for r in stack.scenario.robots]
    stack.send_signal("fleetd", signal.SIGSTOP)
    try:
        time.sleep(3.0)      # three seconds frozen: longer than latch_after_s (1 s)
    finally:
        stack.send_signal("fleetd", signal.SIGCONT)

    def paused():
        status, body = stack.request("GET", "/mission")
        return status == 200 and body["state"] == "stop" and body
    wait_for(paused, 30, "fleetd to pause the mission")
    status, body = stack.request("GET", "/events?kind=group_held")
    assert status == 200 and body["events"], "the pause says why"
    # fleetd is back and commanding, but the group holds: two seconds of ground truth at rest
    thawed = observer.latest_truth().stamp_s
    wait_for(lambda: observer.latest_truth().stamp_s > thawed + 2.0, 30, "two seconds to pass")
    with observer.lock:
        later = [t for t in observer.truth if t.stamp_s > thawed]
        held = {rid: observer.states[rid][-1].halt.value for rid in ids}
    assert all(abs(r.v_mps) < 1e-6 for t in later for r in t.robots), "a robot moved before the operator resumed"
    assert set(held.values()) == {"await_release"}, held

    status, body = stack.request("POST", "/mission/resume")
    assert status == 200, body

    def going():
        with observer.lock:
            return all(observer.states[rid][-1].halt.value == "none" for rid in ids)
    wait_for(going, 30, "the operator's resume to release every robot")
    assert not observer.collisions
