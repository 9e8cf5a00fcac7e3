"""Issue 16: one group of real and simulated robots (hil_mixed), with the real processes: r2 on the
``mavlink`` driver against the simulator's ArduPilot Rover (signed MAVLink 2 over UDP), r3 on the
``parts`` driver against the simulator's RoboClaw and RPLIDAR on ptys and a real gpsd reading its
NMEA, r1 and r4 on the bus.

* ``fleet-sim run --scenario hil_mixed --exit-when-done`` completes the mission and prints the
  headless run's metrics line, and the headless run of the same scenario agrees;
* faults are handled: gpsd killed on r3's "board" and another GCS putting r2's vehicle in HOLD
  take each out of the group with the reason (API, events, dashboard), the rest go on, and each
  comes back only on the operator's rejoin (a click on the dashboard for one)."""
from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from agents.drivers.mavlink_io import load_signing_key, mav, mavutil
from sim_backends.config.process_configs import rover_system_id
from sim_backends.runtime.launch import Stack
from tests.conftest import free_port, free_port_range, wait_for
from tests.e2e.conftest import Observer
from tests.e2e.test_dashboard import browser, page, sign_in  # noqa: F401  (fixtures)

pytestmark = [pytest.mark.e2e]
# Hardware runs in real time.  At 2x, the MAVLink robot's latency doubles in simulated time (its
# targets and odometry go at wall-clock rates) and r2 touched r4 once in a re-form (1 run of 3).
SPEED = 1.0


def needs_gpsd():
    from sim_backends.devices.gnss import gpsd_binary

    if gpsd_binary() is None:
        pytest.skip("gpsd is not installed (Debian: apt-get install gpsd; .ci/run installs it)")


def test_the_mixed_mission_runs_to_its_end_like_the_headless_run(tmp_path):
    needs_gpsd()
    cmd = [sys.executable, "-m", "sim_backends.cli.main", "run", "--scenario", "hil_mixed", "--exit-when-done",
           "--speed", str(SPEED),
           "--run-dir", str(tmp_path / "run"), "--port", str(free_port()), "--bus-port", str(free_port_range(12))]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    assert lines, f"no metrics line; rc {out.returncode}\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}"
    dist = json.loads(lines[-1])
    assert out.returncode == 0 and dist["success"], dist
    assert dist["collisions"] == 0 and dist["goals_reached"] == dist["goals_total"] == 2
    assert dist["min_robot_clearance_m"] > 0.0
    head = subprocess.run([sys.executable, "-m", "sim_backends.cli.main", "run", "--scenario", "hil_mixed",
                           "--headless"], capture_output=True, text=True, timeout=600)
    headless = json.loads(head.stdout.strip().splitlines()[-1])
    assert headless["success"] and headless["goals_reached"] == dist["goals_reached"]
    assert set(dist) == set(headless), "the same metrics, by name"
    # every robot's log says which driver it ran
    run = tmp_path / "run"
    assert "GUIDED and armed: driving" in (run / "r2.log").read_text()
    assert "scanning" in (run / "r3.log").read_text() and "serial timeout" in (run / "r3.log").read_text()


class OtherGcs:
    """A second ground station on r2's vehicle (the run's signing key): someone else's hand."""

    def __init__(self, stack: Stack):
        self.sysid = rover_system_id(stack.scenario, "r2")
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{stack.rover_ports['r2']}", source_system=254,
                                               source_component=190, dialect="ardupilotmega")
        self.conn.setup_signing(load_signing_key(stack.mavlink_key), sign_outgoing=True)

    def hold(self):
        self.conn.mav.command_long_send(self.sysid, 1, mav.MAV_CMD_DO_SET_MODE, 0,
                                        mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 0, 0, 0, 0, 0)

    def close(self):
        self.conn.close()


def test_faulted_robots_leave_the_group_and_come_back_on_the_operators_rejoin(tmp_path, page):  # noqa: F811
    needs_gpsd()
    base = free_port_range(12)
    stack = Stack("hil_mixed", tmp_path / "run", base_port=base, api_port=free_port(), speed_factor=SPEED,
                  fleet=f"hil{base}")
    stack.start()
    observer = Observer(stack)
    gcs = None
    try:
        stack.wait_online(timeout_s=120)
        stack.start_mission()
        wait_for(lambda: stack.request("GET", "/mission")[1]["state"] == "keep_formation", 90,
                 "the group under way in formation", poll_s=0.3)

        stack.kill("gpsd-r3", signal.SIGTERM)               # r3's gpsd gone
        gcs = OtherGcs(stack)

        def r2_out():
            gcs.hold()                                      # another GCS puts r2's vehicle in HOLD
            return stack.request("GET", "/robots/r2")[1].get("benched")
        assert "now HOLD" in wait_for(r2_out, 30, "r2 out of the group: its vehicle taken", poll_s=0.5)
        r3 = wait_for(lambda: (r := stack.request("GET", "/robots/r3")[1]).get("benched") and r, 30,
                      "r3 out of the group: gpsd gone")
        assert "gpsd" in r3["benched"] and r3["halt"] == "driver_fault"
        _, events = stack.request("GET", "/events?kind=robot_faulted")
        assert {e["data"]["robot_id"] for e in events["events"]} == {"r2", "r3"}
        state = stack.request("GET", "/mission")[1]["state"]
        assert state in ("reform", "keep_formation"), f"the others go on (state {state})"

        def reassigned():       # the shape filled again by the robots left: r4 alone behind the leader
            _, ev = stack.request("GET", "/events?kind=robots_assigned")
            return ev["events"] and {s[0] for s in ev["events"][-1]["data"]["slots"]} == {"r4"}
        wait_for(reassigned, 30, "the slots assigned again without r2 and r3")

        # the dashboard says which robot and why, with a Rejoin button
        sign_in(page, stack, stack.token)
        page.wait_for_selector('li[data-robot="r3"] .why', timeout=30_000)
        assert "out of the group" in page.inner_text('li[data-robot="r3"]')
        assert "gpsd" in page.inner_text('li[data-robot="r3"]')

        stack.start(["gpsd-r3"])                             # gpsd back: r3 stays out until the rejoin
        wait_for(lambda: "rejoin" in (stack.request("GET", "/robots/r3")[1].get("fault") or ""), 30,
                 "r3's fault latched for the rejoin")
        assert stack.request("GET", "/robots/r3")[1]["benched"]
        page.click('li[data-robot="r3"] button.rejoin')
        wait_for(lambda: stack.request("GET", "/robots/r3")[1]["benched"] is None, 30, "r3 back on the rejoin")
        status, body = stack.request("POST", "/robots/r2/rejoin")
        assert status == 202, body
        wait_for(lambda: stack.request("GET", "/robots/r2")[1]["benched"] is None, 30,
                 "r2 back: its driver set GUIDED again")
        _, back = stack.request("GET", "/events?kind=robot_rejoined")
        rejoined = {(e["data"]["robot_id"], e["data"]["by"]) for e in back["events"]}
        assert {("r2", "operator"), ("r3", "operator")} <= rejoined
        assert all(by == "before the mission" for rid, by in rejoined - {("r2", "operator"), ("r3", "operator")}), \
            "only start-up faults (the vehicle not yet in GUIDED) clear without the operator"

        def moving_again():
            with observer.lock:
                return all(observer.states.get(r) and observer.states[r][-1].halt.value == "none" for r in ("r2", "r3"))
        wait_for(moving_again, 60, "r2 and r3 commanded again")

        def finished():
            m = stack.request("GET", "/mission")[1]
            return m["state"] == "initial" and m["goals_reached"] == 2
        wait_for(finished, 240, "the mission finished by the four again", poll_s=0.5)
        assert not observer.collisions, observer.collisions
    finally:
        if gcs is not None:
            gcs.close()
        observer.close()
        stack.stop()
