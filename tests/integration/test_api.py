"""The REST/WebSocket API over a real station runtime on a real Zenoh bus.

Robot states are published by a second bus session, exactly as agents publish them.
"""
import json
import time

import pytest

from agents.wire.keys import FleetKeys
from agents.wire.messages import (
    Pose2D,
    RobotAutomatonState,
    RobotRole,
    RobotState,
    SlotCommand,
)
from fleetd.config import StationConfig
from fleetd.runtime.station_runtime import StationRuntime
from tests.conftest import api_client, wait_for

KEYS = FleetKeys("test")


@pytest.fixture
def api(bus_mesh):
    cfg = StationConfig.model_validate({
        "bus": bus_mesh.config().model_dump(),
        "map": {"bounds_m": [-20, -20, 40, 20],
                "obstacles": [{"name": "rock", "polygon_m": [[10, 5], [12, 5], [12, 7]]}]},
    })
    rt = StationRuntime(cfg)
    rt.start()
    robots = bus_mesh()
    client = api_client(rt)
    yield client, rt, robots
    client.close()
    rt.close()


def report(bus, rid, x, y, role=RobotRole.FOLLOWER):
    bus.publish(KEYS.robot_state(rid), RobotState(
        stamp_s=time.time(), robot_id=rid, role=role, pose=Pose2D(x_m=x, y_m=y, yaw_rad=0.0), v_mps=0.0,
        omega_radps=0.0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.001, automaton=RobotAutomatonState.STATIONARY))


def bring_online(client, robots, ids=("r1", "r2")):
    for rid in ids:
        robots.declare_presence(KEYS.alive_agent(rid))

    def all_online():
        for i, rid in enumerate(ids):
            report(robots, rid, -2.0 * i, 0.0, RobotRole.LEADER if i == 0 else RobotRole.FOLLOWER)
        fleet = client.get("/api/v1/fleet").json()
        return fleet["robots_online"] == len(ids) and all(r["pose"] for r in fleet["robots"])

    wait_for(all_online, 15, "robots online in /fleet", poll_s=0.1)


def test_fleet_and_robots(api):
    client, _rt, robots = api
    bring_online(client, robots)
    fleet = client.get("/api/v1/fleet").json()
    assert fleet["fleet"] == "test" and fleet["coordinator_state"] == "initial"
    assert [r["robot_id"] for r in fleet["robots"]] == ["r1", "r2"]
    r1 = client.get("/api/v1/robots/r1").json()
    assert r1["role"] == "leader" and r1["online"] and r1["pose"]["x_m"] == 0.0
    assert len(client.get("/api/v1/robots").json()) == 2


def test_unknown_robot_is_404(api):
    client, _rt, _robots = api
    r = client.get("/api/v1/robots/nope")
    assert r.status_code == 404
    assert r.json()["error"] == "unknown_robot" and "nope" in r.json()["message"]


def test_goal_inside_an_obstacle_or_outside_is_422_naming_the_point(api):
    client, _rt, _robots = api
    r = client.post("/api/v1/mission/goals", json={"goals": [{"x_m": 5, "y_m": 0}, {"x_m": 11.5, "y_m": 5.5}]})
    assert r.status_code == 422
    body = r.json()
    assert body["error"] == "goal_rejected" and body["field"] == "body.goals.1"
    assert "(11.5, 5.5)" in body["message"] and "rock" in body["message"]
    r = client.post("/api/v1/mission/goals", json={"goals": [{"x_m": 500, "y_m": 0}]})
    assert r.status_code == 422 and "outside the world" in r.json()["message"]
    assert client.get("/api/v1/mission").json()["goals"] == []   # nothing was half-applied


@pytest.mark.parametrize("body,field", [
    ({"goals": [{"x_m": "east", "y_m": 0}]}, "body.goals.0.x_m"),
    ({"goals": [{"x_m": 1}]}, "body.goals.0.y_m"),
    ({"goals": []}, "body.goals"),
    ({"goals": [{"x_m": 1, "y_m": 2, "z_m": 3}]}, "body.goals.0.z_m"),
    ({}, "body.goals"),
])
def test_bad_request_bodies_name_the_field(api, body, field):
    client, _rt, _robots = api
    r = client.post("/api/v1/mission/goals", json=body)
    assert r.status_code == 422
    assert r.json()["field"] == field and field in r.json()["message"]


def test_non_json_body_is_422(api):
    client, _rt, _robots = api
    r = client.post("/api/v1/mission/goals", content=b"{not json", headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and r.json()["error"] == "invalid_request"


def test_commands_the_state_does_not_allow_are_409_with_the_state(api):
    client, _rt, robots = api
    for cmd in ("pause", "resume"):
        r = client.post(f"/api/v1/mission/{cmd}")
        assert r.status_code == 409
        assert r.json()["state"] == "initial" and "initial" in r.json()["message"]
    r = client.post("/api/v1/mission/start")
    assert r.status_code == 409 and "no goals" in r.json()["message"]


def test_start_pause_resume_stop_and_commands_on_the_bus(api):
    client, rt, robots = api
    got = []
    robots.subscribe(KEYS.robot_cmd("r2"), SlotCommand, lambda k, m: got.append(m))
    bring_online(client, robots)
    assert client.post("/api/v1/mission/goals", json={"goals": [{"x_m": 10, "y_m": 0}]}).status_code == 200
    r = client.post("/api/v1/mission/start")
    assert r.status_code == 200 and r.json()["state"] == "reform"
    wait_for(lambda: any(c.mode.value == "transform" for c in got), 10, "a transform command to r2 on the bus")
    assert client.post("/api/v1/mission/start").status_code == 409
    assert client.post("/api/v1/mission/pause").json()["state"] == "stop"
    assert client.post("/api/v1/mission/resume").json()["state"] == "reform"
    mission = client.post("/api/v1/mission/stop").json()
    assert mission["state"] == "initial"
    assert [t["input"] for t in mission["transitions"]] == ["movement", "pause_p", "movement", "wait"]
    deadlines = [c.deadline_s - c.stamp_s for c in got]
    assert deadlines and all(d == pytest.approx(rt.cfg.safety.command_ttl_s) for d in deadlines)


def test_stream_pushes_fleet_state(api):
    """Frames keep coming with fresh state (the rate itself is measured by the benchmark)."""
    client, _rt, robots = api
    bring_online(client, robots)
    with client.websocket_connect("ws://127.0.0.1/api/v1/stream") as ws:
        frames = [json.loads(ws.receive_text()) for _ in range(12)]
    assert all(f["coordinator_state"] == "initial" and len(f["robots"]) == 2 for f in frames)
    clocks = [f["clock_s"] for f in frames]
    assert clocks == sorted(clocks) and clocks[-1] > clocks[0]


def test_openapi_documents_the_api(api):
    client, _rt, _robots = api
    spec = client.get("/openapi.json").json()
    for path in ("/api/v1/fleet", "/api/v1/robots", "/api/v1/robots/{robot_id}", "/api/v1/mission",
                 "/api/v1/mission/goals", "/api/v1/mission/start", "/api/v1/mission/stop"):
        assert path in spec["paths"], path
    assert client.get("/docs").status_code == 200


def test_malformed_bus_messages_are_counted_and_fleetd_goes_on(api):
    client, rt, robots = api
    bring_online(client, robots, ids=("r1",))
    for payload in (b"garbage", b"{}", b'{"schema": 9, "kind": "robot_state"}'):
        robots.put_bytes(KEYS.robot_state("r1"), payload)
    # A state whose robot id does not match its key is refused too.
    robots.publish(KEYS.robot_state("r1"), RobotState(
        stamp_s=time.time(), robot_id="r2", role=RobotRole.FOLLOWER, pose=Pose2D(x_m=0, y_m=0, yaw_rad=0),
        v_mps=0, omega_radps=0, var_x_m2=0, var_y_m2=0, var_yaw_rad2=0, automaton=RobotAutomatonState.STATIONARY))
    fleet = wait_for(lambda: (f := client.get("/api/v1/fleet").json()) and sum(f["bus_dropped"].values()) >= 4 and f,
                     10, "the drops to be counted")
    assert set(fleet["bus_dropped"]) >= {"malformed", "invalid", "wrong_robot"}
    assert [r["robot_id"] for r in fleet["robots"]] == ["r1"]
    report(robots, "r1", 3.0, 4.0, RobotRole.LEADER)
    wait_for(lambda: client.get("/api/v1/robots/r1").json()["pose"]["x_m"] == 3.0, 10, "a good state after the bad ones")


def test_plan_endpoint(api):
    client, rt, robots = api
    body = client.get("/api/v1/plan").json()
    assert body["planner"] == "straight_line" and body["plans"] == 0 and body["route"] == []


def test_formations_list_the_shapes_with_their_counts_and_a_choice_re_forms_the_group(api):
    client, rt, robots = api
    got = []
    robots.subscribe(KEYS.robot_cmd("r3"), SlotCommand, lambda k, m: got.append(m))
    bring_online(client, robots, ("r1", "r2", "r3", "r4"))
    body = client.get("/api/v1/formations").json()
    assert body["current"] == "wedge" and body["group_size"] == 4 and body["state"] == "initial"
    by_name = {s["name"]: s for s in body["shapes"]}
    assert set(by_name) >= {"wedge", "column", "line", "grid", "diamond", "circle"}
    ring = by_name["circle"]
    assert ring["symmetry_order"] == 8 and ring["configurations"] == 24 // 8 and ring["arrangements"] == 24
    assert by_name["column"]["width_m"] == 0.0 and len(by_name["column"]["slots"]) == 4
    # a bad name is 422 naming the field and the known shapes
    r = client.post("/api/v1/formation", json={"name": "blob"})
    assert r.status_code == 422 and r.json()["field"] == "body.name" and "column" in r.json()["message"]
    # under way: the group re-forms into the column (transformation), slots on the leader's axis
    assert client.post("/api/v1/mission/goals", json={"goals": [{"x_m": 10, "y_m": 0}]}).status_code == 200
    assert client.post("/api/v1/mission/start").status_code == 200
    r = client.post("/api/v1/formation", json={"name": "column"})
    assert r.status_code == 200 and r.json()["current"] == "column" and r.json()["state"] == "reform"
    mission = client.get("/api/v1/mission").json()
    assert mission["formation"] == "column" and mission["transitions"][-1]["input"] == "transformation"

    def on_the_axis():
        return got and got[-1].mode.value == "transform" and abs(got[-1].target.y_m) < 1e-6 and got[-1].target.x_m < -1
    wait_for(on_the_axis, 10, "r3's column slot behind the leader")
    # stopped: refused with the state
    assert client.post("/api/v1/mission/pause").json()["state"] == "stop"
    r = client.post("/api/v1/formation", json={"name": "wedge"})
    assert r.status_code == 409 and r.json()["state"] == "stop"


def test_the_api_docs_need_no_internet(api):
    """/docs and /redoc load their scripts and styles from fleetd itself, not a CDN."""
    import re

    client, _rt, _robots = api
    for page in ("/docs", "/redoc"):
        html = client.get(page).text
        assets = re.findall(r'(?:src|href)="([^"]+)"', html)
        assert assets, page
        assert not [a for a in assets if a.startswith(("http:", "https:", "//"))], (page, assets)
        for asset in assets:
            r = client.get(asset)
            assert r.status_code == 200 and len(r.content) > 1000, (page, asset, r.status_code)
    js = client.get("/docs-static/swagger-ui-bundle.js")
    assert js.status_code == 200 and "javascript" in js.headers["content-type"]


def test_a_faulted_robot_is_shown_out_of_the_group_and_asked_back_over_the_bus(api):
    """Issue 16 part 5: the robot's fault on its state, the API showing which robot and why, and
    POST /robots/{id}/rejoin sending its agent a RejoinRequest (202); 404 / 409 otherwise."""
    from agents.wire.messages import RejoinRequest

    client, rt, robots = api
    bring_online(client, robots)
    assert client.post("/api/v1/robots/r9/rejoin").status_code == 404
    resp = client.post("/api/v1/robots/r2/rejoin")
    assert resp.status_code == 409 and "is in the group" in resp.json()["message"]
    heard = []
    robots.subscribe(KEYS.robot_rejoin("r2"), RejoinRequest, lambda _k, m: heard.append(m))
    fault = "vehicle left GUIDED: now MANUAL (RC or another GCS)"

    def shown():
        robots.publish(KEYS.robot_state("r2"), RobotState(
            stamp_s=time.time(), robot_id="r2", role=RobotRole.FOLLOWER, pose=Pose2D(x_m=-2.0, y_m=0.0, yaw_rad=0.0),
            v_mps=0.0, omega_radps=0.0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.001,
            automaton=RobotAutomatonState.STATIONARY, fault=fault, driver="mavlink", battery_v=12.1))
        r = client.get("/api/v1/robots/r2").json()
        return r["benched"] == fault and r
    r = wait_for(shown, 15, "r2 shown out of the group with its fault", poll_s=0.1)
    assert r["fault"] == fault and r["driver"] == "mavlink" and r["battery_v"] == pytest.approx(12.1)
    events = client.get("/api/v1/events?kind=robot_faulted").json()["events"]
    assert events and events[0]["data"]["robot_id"] == "r2"
    resp = client.post("/api/v1/robots/r2/rejoin")
    assert resp.status_code == 202 and resp.json()["rejoin_asked"] is True
    wait_for(lambda: heard, 15, "the RejoinRequest on the bus")
    assert heard[0].robot_id == "r2" and heard[0].epoch == rt.station.safety.epoch
