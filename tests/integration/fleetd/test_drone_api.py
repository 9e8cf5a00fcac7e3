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
# A vehicle whose EKF is ready within 2 simulated seconds, for the tests that are not about its timeline.
QUICK = DroneSpec(estimator={"gps_fix_s": 0.5, "origin_s": 1.0, "arm_ready_s": 2.0})


@pytest.fixture
def make_drone_api(bus_mesh):
    """fleetd with a strict simulated ArduCopter over real UDP; ``spec`` / ``drone`` / ``withhold``
    change the vehicle, fleetd's [drone] table, and streams the vehicle accepts but never sends."""
    made = []

    def make(spec: DroneSpec = QUICK, drone: dict | None = None, withhold: tuple[str, ...] = ()):
        port = free_port()
        cfg = StationConfig.model_validate({
            "bus": bus_mesh.config().model_dump(),
            "map": {"bounds_m": [-100, -100, 100, 100]},
            "drone": {"url": f"udpin:127.0.0.1:{port}", "gcs_heartbeat_hz": SPEED, "heartbeat_timeout_s": 2.0,
                      "setpoint_hz": 4.0, "takeoff_alt_m": 10.0,
                      "escort": {"min_alt_m": 12.0, "max_alt_m": 40.0}, **(drone or {})},
        })
        rt = StationRuntime(cfg)
        rt.start()
        sim = SimDrone(spec, OriginConfig(), f"udpout:127.0.0.1:{port}", speed_factor=SPEED, withhold=withhold)
        sim.start()
        client = api_client(rt)
        made.append((client, sim, rt))
        wait_for(lambda: client.get("/api/v1/drone").json()["link"] == "connected", 15, "the drone link", poll_s=0.1)
        return client, rt, sim, bus_mesh

    yield make
    for client, sim, rt in made:
        client.close()
        sim.close()
        rt.close()


@pytest.fixture
def drone_api(make_drone_api):
    return make_drone_api()


def events(client, kind):
    return [e["data"] for e in client.get("/api/v1/events", params={"kind": kind}).json()["events"]]


def test_drone_state_in_fleet_and_drone(drone_api):
    client, _rt, _drone, _ = drone_api
    # Everything fleetd needs arrives because fleetd asked for it: the vehicle streams nothing unasked.
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["position"] and d["home"]
                 and d["gcs_failsafe"] and all(s["state"] == "ok" for s in d["streams"]) and d, 20,
                 "every requested stream arriving, home and FS_GCS_ENABLE read")
    assert d["armed"] is False and d["landed"] is True and d["mode"] == "STABILIZE" and d["behaviour"] == "idle"
    assert d["flight"] == "on_ground" and d["landed_source"] == "extended_sys_state"
    assert d["battery_pct"] == 100 and d["gps_fix"] == 3 and d["prearm_ok"] is True
    assert client.get("/api/v1/fleet").json()["drone"]["link"] == "connected"
    assert {s["message"] for s in d["streams"]} >= {"GLOBAL_POSITION_INT", "EXTENDED_SYS_STATE", "SYS_STATUS"}
    assert all(age < 3.0 for part, age in d["ages_s"].items() if part != "home") and "position" in d["ages_s"]
    # ArduCopter's default FS_GCS_ENABLE = 0 is read and reported, in the API and the event log.
    assert d["gcs_failsafe"] == "off"
    wait_for(lambda: any("FS_GCS_ENABLE is 0" in e["what"] for e in events(client, "drone_telemetry")), 10,
             "the GCS failsafe warning in the event log")


def test_a_stream_the_vehicle_never_sends_is_reported_and_landed_is_inferred(make_drone_api):
    client, _rt, drone, _ = make_drone_api(withhold=("EXTENDED_SYS_STATE",))
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and any(
        s["message"] == "EXTENDED_SYS_STATE" and s["state"] == "missing" for s in d["streams"]) and d, 30,
        "EXTENDED_SYS_STATE reported missing")
    wait_for(lambda: any("EXTENDED_SYS_STATE is missing" in e["what"] for e in events(client, "drone_telemetry")), 10,
             "the missing stream in the event log")
    assert d["landed"] is True and d["landed_source"] == "inferred"
    r = client.post("/api/v1/drone/escort", json={"arm_and_takeoff": True})
    assert r.status_code == 202, r.json()
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["phase"] == "flying" and d, 60, "airborne")
    assert d["landed"] is False and d["landed_source"] == "inferred" and d["rel_alt_m"] >= 2.0


def test_before_the_ekf_origin_there_is_no_position_and_the_takeoff_waits_for_it(make_drone_api):
    spec = DroneSpec(estimator={"gps_fix_s": 8.0, "origin_s": 40.0, "arm_ready_s": 44.0})   # 5 s of wall time at 8x
    client, _rt, drone, _ = make_drone_api(spec)
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and "position" in d["ages_s"] and d, 10,
                 "GLOBAL_POSITION_INT arriving")
    assert d["position"] is None and d["alt_m"] is None and "no EKF origin" in d["unavailable"]["position"] \
        or "GPS fix" in d["unavailable"]["position"]
    r = client.post("/api/v1/drone/escort", json={"arm_and_takeoff": True})
    assert r.status_code == 202 and r.json()["phase"] == "waiting_for_vehicle"     # not a 409, not a 200
    d = client.get("/api/v1/drone").json()
    assert d["phase"] == "waiting_for_vehicle" and "position" in d["progress"] and not drone.autopilot.armed
    assert drone.autopilot.mode.name == "STABILIZE"                                # nothing asked of it yet
    wait_for(lambda: client.get("/api/v1/drone").json()["phase"] == "flying", 60, "the take-off once ready")
    d = client.get("/api/v1/drone").json()
    assert d["position"] is not None and math.dist((d["position"]["x_m"], d["position"]["y_m"]),
                                                   DroneSpec().home_m) < 3.0


def test_without_the_ekf_report_a_refused_arming_puts_the_mode_back_and_is_tried_again(make_drone_api):
    """A vehicle that sends no EKF_STATUS_REPORT: fleetd sees a position and tries; ArduCopter accepts
    GUIDED and refuses to arm ("Arm: Need Position Estimate") until its EKF is ready.  (fleetd first
    waits for the asked-for report, ~6 s, until it calls it missing: the EKF is ready at 15 s.)"""
    spec = DroneSpec(estimator={"gps_fix_s": 1.0, "origin_s": 2.0, "arm_ready_s": 120.0})
    client, _rt, drone, _ = make_drone_api(spec, withhold=("EKF_STATUS_REPORT",))
    wait_for(lambda: client.get("/api/v1/drone").json()["position"], 20, "a position")
    modes = []
    drone.bystander(lambda ap, now: modes.append((ap.mode.name, ap.armed)) and False)
    assert client.post("/api/v1/drone/escort", json={"arm_and_takeoff": True}).status_code == 202
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and "Need Position Estimate" in d["progress"]
                 and d, 30, "the refusal in the progress")
    assert d["phase"] == "waiting_for_vehicle" and "trying again" in d["progress"]

    def guided_disarmed_runs():
        return list(_runs([k for k, (m, armed) in enumerate(list(modes)) if m == "GUIDED" and not armed]))
    runs = wait_for(lambda: (r := guided_disarmed_runs()) and len(r) >= 2 and r, 30, "a second try")
    # Between the tries the vehicle was put back in STABILIZE: never left waiting in GUIDED, disarmed.
    assert ("STABILIZE", False) in modes[runs[0][-1]:runs[1][0]]
    assert max(len(r) for r in runs) < 50 * 2 * SPEED                 # at most ~2 s of wall time each
    assert not drone.autopilot.armed


def _runs(indices):
    run = []
    for k in indices:
        if run and k != run[-1] + 1:
            yield run
            run = []
        run.append(k)
    if run:
        yield run


def test_home_is_set_back_to_the_configured_point_after_arming(make_drone_api):
    client, _rt, drone, _ = make_drone_api(drone={"home_m": [3.0, -2.0]})
    assert client.post("/api/v1/drone/escort", json={"arm_and_takeoff": True}).status_code == 202
    wait_for(lambda: client.get("/api/v1/drone").json()["phase"] == "flying", 60, "airborne")
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["home"] and math.dist(
        (d["home"]["x_m"], d["home"]["y_m"]), (3.0, -2.0)) < 0.1 and d, 10, "home at (3, -2) in the telemetry")
    assert math.dist(drone.autopilot.home[:2], (3.0, -2.0)) < 0.1                 # and on the vehicle
    assert any("home set to (3.0, -2.0)" in e["what"] for e in events(client, "drone_progress"))


def test_a_vehicle_never_ready_fails_the_behaviour_with_its_reason_and_keeps_its_mode(make_drone_api):
    spec = QUICK.model_copy(update={"params": {"BATT_LOW_MAH": 6000}})              # more than the 5000 mAh it has: pre-arm fails
    client, _rt, drone, _ = make_drone_api(spec, {"ready_timeout_s": 6.0})
    r = client.post("/api/v1/drone/escort", json={"arm_and_takeoff": True})
    assert r.status_code == 202
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["phase"] == "failed" and d, 30,
                 "the behaviour to fail")
    assert "pre-arm" in d["last_error"] and "Battery below BATT_LOW_MAH" in d["last_error"]
    assert not drone.autopilot.armed and drone.autopilot.mode.name == "STABILIZE"
    failed = wait_for(lambda: events(client, "drone_failed"), 10, "the failure in the event log")
    assert failed[-1]["behaviour"] == "escort" and "Battery" in failed[-1]["reason"]


def test_a_takeoff_cancelled_on_the_ground_is_a_failure_and_the_mode_goes_back(make_drone_api):
    client, _rt, drone, _ = make_drone_api()
    # A bystander's position target the moment the take-off starts: the vehicle sits, then disarms.
    drone.bystander(lambda ap, now: ap.taking_off and ap.land_complete and ap.goto(5.0, 5.0, 10.0) is None)
    assert client.post("/api/v1/drone/escort", json={"arm_and_takeoff": True}).status_code == 202
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["phase"] == "failed" and d, 60,
                 "the behaviour to fail")
    assert "disarmed on the ground without taking off" in d["last_error"]
    wait_for(lambda: any("disarmed on the ground" in e["reason"] for e in events(client, "drone_failed")), 10,
             "the failure in the event log")
    wait_for(lambda: drone.autopilot.mode.name == "STABILIZE", 10, "the mode put back as it was")


def test_a_vehicle_that_does_not_climb_fails_and_is_landed(make_drone_api):
    spec = DroneSpec(estimator=QUICK.estimator, limits={"climb_mps": 0.05})
    client, _rt, drone, _ = make_drone_api(spec, {"climb_timeout_s": 3.0})
    assert client.post("/api/v1/drone/escort", json={"arm_and_takeoff": True}).status_code == 202
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["phase"] == "failed" and d, 60,
                 "the behaviour to fail")
    assert "did not climb to 2 m within 3 s" in d["last_error"]
    wait_for(lambda: not drone.autopilot.armed, 60, "the vehicle landed and disarmed")


def test_survey_needs_consent_to_arm_then_flies_the_lanes(drone_api):
    client, _rt, drone, _ = drone_api
    area = [{"x_m": 0, "y_m": 0}, {"x_m": 20, "y_m": 0}, {"x_m": 20, "y_m": 12}, {"x_m": 0, "y_m": 12}]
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
    assert r.status_code == 202, r.json()                  # from the ground: the take-off is under way
    body = r.json()
    assert body["drone"]["behaviour"] == "survey" and len(body["waypoints"]) >= 4 and body["line_spacing_m"] > 0
    # GUIDED, arm, AUTO, MISSION_START: ArduCopter does not start AUTO on the ground on the mode alone.
    wait_for(lambda: client.get("/api/v1/drone").json()["phase"] == "flying", 60, "airborne in AUTO")
    assert client.get("/api/v1/drone").json()["mode"] == "AUTO"
    # The lanes, then the mission's RTL item flown inside AUTO: fleetd calls it returning ...
    d = wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["phase"] == "returning" and d, 120,
                 "the survey's lanes flown")
    assert d["mode"] == "AUTO"
    # ... and idle once the vehicle has landed and disarmed.
    wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["behaviour"] == "idle" and d["landed"]
             and not d["armed"], 120, "the return, landing and disarm")
    assert math.dist((drone.autopilot.state.x, drone.autopilot.state.y), drone.autopilot.home[:2]) < 1.0
    progress = wait_for(lambda: (w := [e["what"] for e in events(client, "drone_progress")])
                        and any("back to idle" in x for x in w) and w, 10, "the steps in the event log")
    assert any("home moved to the arming point" in w for w in progress) and any("lanes are flown" in w for w in progress)
    # Each change of the drone's link, mode, arming, behaviour or phase is in the event log, in order.
    seen = [(e["mode"], e["armed"], e["behaviour"], e["phase"]) for e in events(client, "drone_mode")]
    order = [("STABILIZE", False, "survey", "waiting_for_vehicle"), ("AUTO", True, "survey", "taking_off"),
             ("AUTO", True, "survey", "flying"), ("AUTO", True, "survey", "returning"), ("STABILIZE", False, "idle", "")]
    at = [next(i for i, x in enumerate(seen) if x[:2] == o[:2] and x[2:] == o[2:]) for o in order[:-1]]
    assert at == sorted(at), seen
    assert seen[-1][1] is False and seen[-1][2] == "idle"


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
    assert r.status_code == 202 and r.json()["behaviour"] == "escort"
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
    # Already flying: the escort asked again is done at once (200).
    assert client.post("/api/v1/drone/escort").status_code == 200
    assert client.post("/api/v1/drone/rtl").json()["behaviour"] == "return"
    wait_for(lambda: (d := client.get("/api/v1/drone").json()) and d["behaviour"] == "idle" and not d["armed"], 120,
             "the return home, landing and idle")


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
