"""The drone in the full simulation (real processes): fleetd's MAVLink link to the simulated
drone, the escort behaviour over the moving group, and camera frames on the bus that show
the robots' ArUco markers where the drone's pose says they are."""
import math

import cv2
import numpy as np
import pytest

from fleetd.perception.camera_model import CameraModel
from fleetd.frames.bus import BusFrameSource
from sim_backends.models.nadir_camera import ARUCO_DICT, CameraPose, ground_homography, project
from tests.conftest import wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.with_drone]


def test_escort_over_the_moving_group_and_frames_on_the_bus(stack, observer):
    stack.wait_online(timeout_s=60)
    drone = wait_for(lambda: (d := stack.request("GET", "/drone")[1]) and d.get("link") == "connected" and d, 30,
                     "fleetd's link to the simulated drone", poll_s=0.3)
    assert drone["landed"] and not drone["armed"]
    status, body = stack.request("POST", "/drone/escort")
    assert status == 409 and "arm_and_takeoff" in body["message"]        # never arms unasked
    status, body = stack.request("POST", "/drone/escort", {"arm_and_takeoff": True})
    assert status == 202, body                                            # from the ground: under way
    stack.start_mission()

    def over_group():
        _, d = stack.request("GET", "/drone")
        t = observer.latest_truth()
        if not d.get("position") or t is None or d["alt_m"] < 10.0:
            return None
        leader = next(r for r in t.robots if r.robot_id == stack.scenario.leader.id)
        return d if math.hypot(d["position"]["x_m"] - leader.pose.x_m, d["position"]["y_m"] - leader.pose.y_m) < 10 \
            else None
    wait_for(over_group, 90, "the drone to hold station over the moving group", poll_s=0.5)

    frames = BusFrameSource(observer.bus, stack.scenario.drone.id)
    def level_frame():
        # the simulated drone pitches up to ~17° on its escort setpoint updates; judge the markers
        # on a frame taken level, as the map does (mapping.max_tilt_deg)
        f = frames.next_frame(0.5)
        return f if f is not None and abs(f.roll_rad) < 0.09 and abs(f.pitch_rad) < 0.09 else None
    frame = wait_for(level_frame, 30, "a level camera frame on the bus")
    assert frame.has_pose and frame.alt_m > 10.0 and frame.image.shape == (960, 1280, 3)
    # The markers the camera shows sit where the frame's pose projects the robots (within the
    # jitter and JPEG noise of the simulated camera; exact agreement is the camera's unit test).
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(ARUCO_DICT), cv2.aruco.DetectorParameters())
    corners, ids, _ = detector.detectMarkers(cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY))
    assert ids is not None and len(ids) >= 3, "the robots' markers should be in view"
    truth = min(observer.truth, key=lambda t: abs(t.stamp_s - frame.stamp_s))
    h = ground_homography(CameraModel(), CameraPose(frame.x_m, frame.y_m, frame.alt_m, frame.yaw_rad,
                                                    frame.roll_rad, frame.pitch_rad))
    by_marker = {k + 1: r for k, r in enumerate(stack.scenario.robots)}
    for mid, c in zip(ids.ravel(), corners):
        robot = next(r for r in truth.robots if r.robot_id == by_marker[int(mid)].id)
        predicted = project(h, np.array([[robot.pose.x_m, robot.pose.y_m]]))[0]
        assert np.linalg.norm(c.reshape(4, 2).mean(axis=0) - predicted) < 15.0   # ~3 sigma of the jitter
    frames.close()

    # fleetd maps the same frames while escorting, and tells each robot where the drone saw it (S11).
    meta = wait_for(lambda: (m := stack.request("GET", "/map")[1]) and m["frames"]["registered"] >= 3 and m, 60,
                    "frames registered into fleetd's map", poll_s=0.5)
    assert meta["available"] and meta["mosaic"]["res_m"] > 0
    def robots_seen():
        robots = stack.request("GET", "/robots")[1]
        seen = [r for r in robots if r["camera"] and (r["camera_fixes_fused"] or 0) > 0]
        return seen if len(seen) >= 3 else None
    seen = wait_for(robots_seen, 60, "camera fixes fused by the agents", poll_s=0.5)
    for r in seen:
        fix = r["camera"]
        truth = min(list(observer.truth), key=lambda t: abs(t.stamp_s - fix["stamp_s"]))
        assert abs(truth.stamp_s - fix["stamp_s"]) < 0.2
        robot = next(x for x in truth.robots if x.robot_id == r["robot_id"])
        # within 4 sigma, plus what the robot drives in one truth period
        err = math.hypot(fix["x_m"] - robot.pose.x_m, fix["y_m"] - robot.pose.y_m)
        assert err < 4 * fix["std_m"] + 0.15, (r["robot_id"], err, fix, meta["frames"])
    assert stack.request("POST", "/drone/rtl")[0] == 200


def test_from_the_ground_survey_then_escort_then_land_through_the_api(stack, observer):
    """The whole drone day through the API, on the strict simulated ArduCopter: it asks for its
    telemetry, waits for the EKF, arms, takes off into a survey (AUTO + MISSION_START), flies
    the lanes, is switched to escorting the moving group, and lands; each step in the event log."""
    stack.wait_online(timeout_s=60)
    d = wait_for(lambda: (d := stack.request("GET", "/drone")[1]) and d.get("link") == "connected"
                 and all(s["state"] == "ok" for s in d["streams"]) and d, 60,
                 "fleetd's link, and every stream it asked for arriving", poll_s=0.5)
    assert d["landed"] and not d["armed"] and d["behaviour"] == "idle"
    hx, hy = stack.scenario.drone.home_m
    area = [{"x_m": hx, "y_m": hy}, {"x_m": hx + 24, "y_m": hy}, {"x_m": hx + 24, "y_m": hy + 16},
            {"x_m": hx, "y_m": hy + 16}]
    status, body = stack.request("POST", "/drone/survey", {"area": area, "alt_m": 15, "arm_and_takeoff": True})
    assert status == 202, body
    d = wait_for(lambda: (d := stack.request("GET", "/drone")[1]) and d["phase"] in ("flying", "failed") and d, 90,
                 "the survey's take-off", poll_s=0.5)
    assert d["phase"] == "flying" and d["mode"] == "AUTO" and d["rel_alt_m"] >= 2.0, d
    wait_for(lambda: stack.request("GET", "/drone")[1]["phase"] == "returning", 120, "the survey's lanes", poll_s=0.5)
    # Airborne and returning in AUTO: the escort takes over at once, and the group moves.
    status, body = stack.request("POST", "/drone/escort")
    assert status == 200 and body["behaviour"] == "escort" and body["phase"] == "flying", body
    stack.start_mission()

    def over_leader():
        _, d = stack.request("GET", "/drone")
        t = observer.latest_truth()
        if not d.get("position") or t is None or d["mode"] != "GUIDED":
            return None
        leader = next(r for r in t.robots if r.robot_id == stack.scenario.leader.id)
        return d if math.hypot(d["position"]["x_m"] - leader.pose.x_m,
                               d["position"]["y_m"] - leader.pose.y_m) < 10 else None
    wait_for(over_leader, 90, "the drone over the moving group", poll_s=0.5)
    status, body = stack.request("POST", "/drone/land")
    assert status == 200 and body["phase"] == "landing"
    wait_for(lambda: (d := stack.request("GET", "/drone")[1]) and d["behaviour"] == "idle" and d["landed"]
             and not d["armed"], 120, "the landing, disarm and idle", poll_s=0.5)
    def progress():
        said = [e["data"]["what"] for e in stack.request("GET", "/events?kind=drone_progress")[1]["events"]]
        return said if any("back to idle" in w for w in said) else None
    said = wait_for(progress, 10, "the return to idle in the event log", poll_s=0.5)   # recorded on fleetd's next tick
    assert "armed" in said and any(w.startswith("airborne") for w in said) and any("lanes are flown" in w for w in said)
    _, failed = stack.request("GET", "/events?kind=drone_failed")
    assert failed["events"] == []
