"""Kill fleetd mid-mission: every agent must stop its robot within the watchdog timeout."""
import math
import signal

import pytest

from agents.config import WatchdogConfig
from tests.conftest import wait_for

pytestmark = pytest.mark.e2e


def test_killing_fleetd_stops_every_robot(stack, observer):
    stack.wait_online(timeout_s=60)
    stack.start_mission()

    def moving():
        t = observer.latest_truth()
        return t is not None and all(abs(r.v_mps) > 0.2 for r in t.robots if r.robot_id == stack.scenario.leader.id)
    wait_for(moving, 60, "the leader to be under way", poll_s=0.1)

    # The newest agent state stamp before the kill: never later than the kill itself, and at
    # most a loop period (plus delivery) earlier, so the delays measured below are upper bounds.
    with observer.lock:
        kill_t = max(states[-1].stamp_s for states in observer.states.values())
    stack.kill("fleetd", signal.SIGKILL)

    timeout = WatchdogConfig().timeout_s
    ids = [r.id for r in stack.scenario.robots]

    def all_halted():
        with observer.lock:
            last = {rid: observer.states[rid][-1] for rid in ids if observer.states.get(rid)}
        return len(last) == len(ids) and all(s.halt.value in ("station_lost", "no_command") and s.cmd_v_mps == 0.0
                                             for s in last.values()) and last
    wait_for(all_halted, 30, "every agent to report a halt")

    # Each agent's first zero-velocity halt came within the timeout, plus 25 Hz periods for:
    # the tick that notices, the staleness of kill_t, the skew between the processes' clocks
    # (each within one clock period of the simulator) and delivery.
    with observer.lock:
        for rid in ids:
            first = next(s for s in observer.states[rid] if s.stamp_s > kill_t and s.halt.value != "none")
            print(f"{rid} halted {first.stamp_s - kill_t:.3f} s after the kill")
            assert first.stamp_s - kill_t <= timeout + 4 * 0.04, f"{rid} halted {first.stamp_s - kill_t:.2f} s after"

    # And the robots physically stopped: braking from at most v_max at the acceleration limit.
    brake = max(r.limits.v_max_mps / r.limits.accel_mps2 for r in stack.scenario.robots)

    def stopped():
        t = observer.latest_truth()
        return t if t and t.stamp_s > kill_t + timeout and all(abs(r.v_mps) < 1e-6 for r in t.robots) else None
    t_stop = wait_for(stopped, 30, "every robot at rest").stamp_s
    with observer.lock:
        first_rest = next(t.stamp_s for t in observer.truth
                          if t.stamp_s > kill_t and all(abs(r.v_mps) < 1e-6 for r in t.robots))
    assert first_rest - kill_t <= timeout + 0.1 + brake + 0.1, f"robots at rest {first_rest - kill_t:.2f} s after the kill"
    print(f"all at rest {first_rest - kill_t:.3f} s after the kill")
    assert t_stop >= first_rest
    assert not observer.collisions
    assert math.isfinite(first_rest)
