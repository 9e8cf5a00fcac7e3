"""The event log through the API: ``GET /api/v1/events`` pages it, the stream carries new events,
and a goal post during a mission says what it replaced.  A real station runtime on a real bus."""
import json

from tests.conftest import wait_for
from tests.integration.test_api import KEYS, api, bring_online  # noqa: F401  (the fixture)


def kinds(body):
    return [e["kind"] for e in body["events"]]


def test_events_record_presence_commands_and_refusals_in_order(api):  # noqa: F811
    client, _rt, robots = api
    bring_online(client, robots)
    assert client.post("/api/v1/mission/start").status_code == 409            # refused: no goals
    assert client.post("/api/v1/mission/goals", json={"goals": [{"x_m": 11.5, "y_m": 5.5}]}).status_code == 422
    assert client.post("/api/v1/mission/goals", json={"goals": [{"x_m": 10, "y_m": 0}]}).status_code == 200
    assert client.post("/api/v1/mission/start").status_code == 200
    body = client.get("/api/v1/events").json()
    seqs = [e["seq"] for e in body["events"]]
    assert seqs == list(range(1, len(seqs) + 1)) and body["last_seq"] == seqs[-1] and body["missed"] == 0
    k = kinds(body)
    assert k.count("robot_joined") == 2
    refused = [e for e in body["events"] if e["kind"] == "operator_command" and not e["data"]["accepted"]]
    assert [e["data"]["command"] for e in refused] == ["start", "goals"]
    assert "no goals queued" in refused[0]["data"]["detail"] and refused[0]["level"] == "warning"
    goal_refused = next(e for e in body["events"] if e["kind"] == "goal_refused")
    assert goal_refused["data"]["goal"] == [11.5, 5.5] and "rock" in goal_refused["data"]["reason"]
    i_goals, i_start = k.index("goals_added"), k.index("coordinator_transition")
    assert i_goals < i_start
    t = body["events"][i_start]
    assert t["data"] == {"source": "initial", "input": "movement", "target": "reform", "output": "transform"}
    assert t["summary"].startswith("coordinator initial --movement--> reform")
    assert all(e["stamp_s"] >= 0 for e in body["events"])


def test_events_page_with_a_cursor_and_filter_by_kind(api):  # noqa: F811
    client, _rt, robots = api
    bring_online(client, robots)
    for _ in range(3):
        client.post("/api/v1/mission/pause")     # refused each time: three events
    first = client.get("/api/v1/events", params={"limit": 2}).json()
    assert len(first["events"]) == 2 and first["next_after"] == first["events"][-1]["seq"]
    rest = client.get("/api/v1/events", params={"after": first["next_after"]}).json()
    assert [e["seq"] for e in rest["events"]][0] == first["next_after"] + 1
    assert rest["next_after"] == rest["last_seq"]
    only = client.get("/api/v1/events", params={"kind": "operator_command"}).json()
    assert kinds(only) == ["operator_command"] * 3
    assert client.get("/api/v1/events", params={"after": rest["last_seq"]}).json()["events"] == []
    bad = client.get("/api/v1/events", params={"kind": "robot_lost,nonsense"})
    assert bad.status_code == 422 and bad.json()["field"] == "query.kind" and "nonsense" in bad.json()["message"]
    assert client.get("/api/v1/events", params={"after": -1}).status_code == 422


def test_a_robot_lost_and_back_is_an_event(api):  # noqa: F811
    client, _rt, robots = api
    bring_online(client, robots, ids=("r1",))
    token = robots.declare_presence(KEYS.alive_agent("r2"))
    wait_for(lambda: "robot_joined" in kinds(client.get("/api/v1/events", params={"after": 1}).json()), 10,
             "robot_joined event for r2")
    token.undeclare()
    wait_for(lambda: "robot_lost" in kinds(client.get("/api/v1/events").json()), 10, "robot_lost event")
    robots.declare_presence(KEYS.alive_agent("r2"))
    wait_for(lambda: "robot_back" in kinds(client.get("/api/v1/events").json()), 10, "robot_back event")
    lost = client.get("/api/v1/events", params={"kind": "robot_lost,robot_back"}).json()["events"]
    assert [(e["kind"], e["data"]["robot_id"]) for e in lost] == [("robot_lost", "r2"), ("robot_back", "r2")]
    assert lost[0]["level"] == "warning" and lost[1]["data"]["away_s"] >= 0


def test_the_stream_carries_new_events(api):  # noqa: F811
    client, _rt, robots = api
    bring_online(client, robots)
    with client.websocket_connect("ws://127.0.0.1/api/v1/stream") as ws:
        first = json.loads(ws.receive_text())
        assert first["events"] == [] and first["coordinator_state"] == "initial"   # only what comes after
        client.post("/api/v1/mission/pause")
        seen = []
        for _ in range(50):
            seen += json.loads(ws.receive_text())["events"]
            if seen:
                break
    assert [e["kind"] for e in seen] == ["operator_command"] and seen[0]["data"]["command"] == "pause"
    with client.websocket_connect("ws://127.0.0.1/api/v1/stream?after=0") as ws:     # a late reader catches up from the log
        backlog = json.loads(ws.receive_text())["events"]
    assert [e["seq"] for e in backlog] == list(range(1, len(backlog) + 1)) and len(backlog) >= 3


def test_goals_posted_during_a_mission_say_what_they_replaced(api):  # noqa: F811
    client, _rt, robots = api
    bring_online(client, robots)
    first = client.post("/api/v1/mission/goals", json={"goals": [{"x_m": 10, "y_m": 0}, {"x_m": 20, "y_m": 0}]}).json()
    assert first["replaced"] == [] and first["message"] == "2 goal(s) queued"
    assert client.post("/api/v1/mission/start").status_code == 200
    r = client.post("/api/v1/mission/goals", json={"goals": [{"x_m": 5, "y_m": 5}]}).json()
    assert r["replaced"] == [{"x_m": 10, "y_m": 0}, {"x_m": 20, "y_m": 0}]
    assert "replacing 2 unreached goal(s) of the mission under way" in r["message"] and "append=true" in r["message"]
    assert r["goals"] == [{"x_m": 5, "y_m": 5}]
    more = client.post("/api/v1/mission/goals", json={"goals": [{"x_m": 6, "y_m": 5}], "append": True}).json()
    assert more["replaced"] == [] and more["message"] == "1 goal(s) appended" and len(more["goals"]) == 2
    added = [e["data"] for e in client.get("/api/v1/events", params={"kind": "goals_added"}).json()["events"]]
    assert [a["replaced"] for a in added] == [[], [[10, 0], [20, 0]], []]


def test_a_collision_the_simulator_reports_is_an_event_naming_the_robots(api):  # noqa: F811
    from agents.wire.messages import CollisionEvent

    client, _rt, robots = api
    bring_online(client, robots)
    robots.publish(KEYS.sim_collision, CollisionEvent(stamp_s=3.0, a="r1", b="r2", what="robot"), reliable=True)
    wait_for(lambda: client.get("/api/v1/events", params={"kind": "collision"}).json()["events"], 10,
             "the collision in the event log")
    e = client.get("/api/v1/events", params={"kind": "collision"}).json()["events"][0]
    assert e["data"] == {"a": "r1", "b": "r2", "what": "robot"} and e["level"] == "warning"
    assert client.get("/api/v1/fleet").json()["collisions"] == 1

    from sim_backends.runtime.launch import console_line
    assert console_line(e) == f"t={e['stamp_s']:.1f} s  !! collision: robots r1 and r2 touched"
