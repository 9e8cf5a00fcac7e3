"""The drone endpoints of fleetd's API, against the simulated drone over real UDP."""
import math
import time

import pytest

from agents.wire.keys import FleetKeys
from agents.wire.messages import Pose2D, RobotAutomatonState, RobotRole, RobotState
from fleetd.config import OriginConfig, StationConfig
from fleetd.runtime.station_runtime import StationRuntime
from sim_backends.runtime.drone_runner import SimDrone
from sim_backends.config.scenario import DroneSpec
from tests.conftest import api_client, free_port, wait_for

SPEED = 8.0


@pytest.fixture
def drone_api(bus_mesh):
    port = free_port()
    cfg = StationConfig.model_validate({
        "bus": bus_mesh.config().model_dump(),
        "map": {"bounds_m": [-100, -100, 100, 100]},
        "drone": {"url": f"udpin:127.0.0.1:{port}", "gcs_heartbeat_hz": SPEED, "heartbeat_timeout_s": 2.0,
                  "setpoint_hz": 4.0, "takeoff_alt_m": 10.0,
                  "escort": {"min_alt_m": 12.0, "max_alt_m": 40.0}},
    })
    rt = StationRuntime(cfg)
    rt.start()
    drone = SimDrone(DroneSpec(), OriginConfig(), f"udpout:127.0.0.1:{port}", speed_factor=SPEED)
    drone.start()
    client = api_client(rt)
    wait_for(lambda: client.get("/api/v1/drone").json()["link"] == "connected", 15, "the drone link", poll_s=0.1)
    yield client, rt, drone, bus_mesh
    client.close()
    drone.close()
    rt.close()


def test_drone_state_in_fleet_and_drone(drone_api):
    client, _rt, _drone, _ = drone_api
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["position"] and d, 10, "telemetry")
    assert d["armed"] is False and d["landed"] is True and d["mode"] == "STABILIZE" and d["behaviour"] == "idle"
    assert d["battery_pct"] == 100
    assert client.get("/api/v1/fleet").json()["drone"]["link"] == "connected"


def test_survey_needs_consent_to_arm_then_flies_the_lanes(drone_api):
    client, _rt, drone, _ = drone_api
    area = [{"x_m": 0, "y_m": 0}, {"x_m": 30, "y_m": 0}, {"x_m": 30, "y_m": 20}, {"x_m": 0, "y_m": 20}]
    r = client.post("/api/v1/drone/survey", json={"area": area, "alt_m": 15})
    assert r.status_code == 409 and "arm_and_takeoff" in r.json()["message"]
    assert not drone.autopilot.armed                      # never armed unasked
    r = client.post("/api/v1/drone/survey", json={"area": area[:2], "alt_m": 15})
    assert r.status_code == 422 and r.json()["field"] == "body.area"
    # issue 13: a huge area is refused before anything is built (it had taken fleetd to 3.9 GB)
    huge = [{"x_m": 0, "y_m": 0}, {"x_m": 1e7, "y_m": 0}, {"x_m": 1e7, "y_m": 1e7}, {"x_m": 0, "y_m": 1e7}]
    r = client.post("/api/v1/drone/survey", json={"area": huge, "alt_m": 15, "arm_and_takeoff": True})
    assert r.status_code == 422 and r.json()["field"] == "body.area" and "more than the 200" in r.json()["message"]
    assert not drone.autopilot.armed
    r = client.post("/api/v1/drone/survey", json={"area": area, "alt_m": 15, "arm_and_takeoff": True})
    assert r.status_code == 200, r.json()
    body = r.json()
    assert body["drone"]["behaviour"] == "survey" and len(body["waypoints"]) >= 4 and body["line_spacing_m"] > 0
    wait_for(lambda: client.get("/api/v1/drone").json()["mode"] == "AUTO", 10, "AUTO")
    n = len(body["waypoints"])
    wait_for(lambda: drone.autopilot.mission_index >= n, 120, "the survey lanes")
    r = client.post("/api/v1/drone/land")
    assert r.status_code == 200 and r.json()["behaviour"] == "land"
    wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["landed"] and not d["armed"], 60, "landing")
    # Each change of the drone's link, mode, arming or behaviour is in the event log, in order.
    def modes():
        return [(e["data"]["mode"], e["data"]["armed"], e["data"]["behaviour"])
                for e in client.get("/api/v1/events", params={"kind": "drone_mode"}).json()["events"]]

    seen = wait_for(lambda: (m := modes()) and m[-1][1] is False and m[-1][2] == "land" and m, 10,
                    "the disarm after landing in the event log")
    assert ("STABILIZE", False, "idle") in seen and ("AUTO", True, "survey") in seen
    assert seen.index(("STABILIZE", False, "idle")) < seen.index(("AUTO", True, "survey"))


def test_escort_follows_the_group(drone_api):
    client, rt, drone, mesh = drone_api
    robots = mesh()
    keys = FleetKeys("test")
    robots.declare_presence(keys.alive_agent("r1"))

    def report(x):
        robots.publish(keys.robot_state("r1"), RobotState(
            stamp_s=time.time(), robot_id="r1", role=RobotRole.LEADER, pose=Pose2D(x_m=x, y_m=20.0, yaw_rad=0.0),
            v_mps=0.5, omega_radps=0.0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.001,
            automaton=RobotAutomatonState.FORMATION))
        return client.get("/api/v1/robots/r1").status_code == 200
    wait_for(lambda: report(10.0), 10, "the robot to be known")
    assert client.post("/api/v1/drone/escort").status_code == 409          # landed, no consent
    r = client.post("/api/v1/drone/escort", json={"arm_and_takeoff": True})
    assert r.status_code == 200 and r.json()["behaviour"] == "escort"
    # Station over the leader, `lead_m` ahead along its heading (east).
    lead = rt.cfg.drone.escort.lead_m

    def over_group():
        report(10.0)
        s = drone.autopilot.state
        return math.hypot(s.x - (10.0 + lead), s.y - 20.0) < 1.0 and s.z > 11.0
    try:
        wait_for(over_group, 60, "the drone to hold station over the group", poll_s=0.2)
    except AssertionError as err:   # say where it was and why, for a run that cannot be repeated
        s = drone.autopilot.state
        raise AssertionError(f"{err}; drone mode {drone.autopilot.mode.name} at ({s.x:.1f}, {s.y:.1f}, {s.z:.1f}), "
                             f"fleetd: {client.get('/api/v1/drone').json()}") from None
    assert client.post("/api/v1/drone/rtl").json()["behaviour"] == "return"


def test_link_down_is_503(drone_api):
    client, _rt, drone, _ = drone_api
    drone.close()
    wait_for(lambda: client.get("/api/v1/drone").json()["link"] == "lost", 10, "the link to be lost")
    for path in ("/api/v1/drone/land", "/api/v1/drone/rtl", "/api/v1/drone/escort"):
        r = client.post(path)
        assert r.status_code == 503 and r.json()["error"] == "drone_link_down"


def test_no_drone_configured_is_404(bus_mesh):
    rt = StationRuntime(StationConfig.model_validate({"bus": bus_mesh.config().model_dump()}))
    client = api_client(rt)
    try:
        r = client.get("/api/v1/drone")
        assert r.status_code == 404 and r.json()["error"] == "no_drone"
        assert client.get("/api/v1/fleet").json()["drone"] is None
    finally:
        client.close()
        rt.close()
