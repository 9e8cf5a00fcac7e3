"""`GET /api/v1/recordings` over a real station runtime: an operator lists and downloads, a viewer
may not, a name outside the directory is not served, and every command lands in the audit log."""
import json

from fleetd.recording.reading import read
from tests.conftest import api_client, wait_for


def test_an_operator_lists_and_downloads_and_a_viewer_may_not(rt):
    op, viewer = api_client(rt), api_client(rt, "viewer")
    status = wait_for(lambda: (lambda r: r["recorder"]["path"] and r["recorder"])(op.get("/api/v1/fleet").json()),
                      30, "the recorder to open its file")
    assert status["enabled"] and status["ok"] and status["error"] is None
    listed = op.get("/api/v1/recordings").json()
    assert [f["recording"] for f in listed] == [True] and not listed[0]["finished"]
    name = listed[0]["id"]
    assert status["path"].endswith(name)
    r = op.get(f"/api/v1/recordings/{name}")
    assert r.status_code == 200 and r.headers["x-recording-finished"] == "false" and r.content[:8] == b"\x89MCAP0\r\n"
    for path in ("/api/v1/recordings", f"/api/v1/recordings/{name}"):
        denied = viewer.get(path)
        assert denied.status_code == 403 and "operator" in denied.json()["message"]
    for bad in ("users.json", "nope.mcap"):
        r = op.get(f"/api/v1/recordings/{bad}")
        assert r.status_code == 404 and r.json()["error"] == "unknown_recording"
    r = op.get("/api/v1/recordings/..%2Fusers.json")     # out of the directory: no route at all
    assert r.status_code == 404 and "token" not in r.text


def test_commands_are_audited_with_who_and_the_answer(rt):
    op, viewer = api_client(rt), api_client(rt, "viewer")
    assert op.post("/api/v1/mission/resume").status_code == 409
    assert viewer.post("/api/v1/mission/stop").status_code == 403
    assert op.post("/api/v1/mission/goals", json={"goals": [{"x_m": 5, "y_m": 0}]}).status_code == 200
    path = wait_for(lambda: op.get("/api/v1/fleet").json()["recorder"]["path"], 30, "the recorder's file")

    def audited():                               # the open file, as far as its last chunk (1 s)
        rec, messages = read(path)
        kept = [json.loads(m.data) for ch, m in messages if ch.topic == "/fleetd/audit"]
        return len(kept) >= 3 and kept
    audit = wait_for(audited, 30, "the three commands in the file", poll_s=0.5)
    assert [(a["method"], a["path"], a["status"]) for a in audit] == [
        ("POST", "/api/v1/mission/resume", 409), ("POST", "/api/v1/mission/stop", 403),
        ("POST", "/api/v1/mission/goals", 200)]
    assert audit[0]["user"] == "test-operator" and audit[0]["answer"]["error"] == "not_allowed_in_state"
    assert audit[1]["user"] is None and audit[1]["answer"]["error"] == "forbidden"    # refused before a route
    assert audit[2]["body"] == {"goals": [{"x_m": 5, "y_m": 0}]} and audit[2]["role"] == "operator"
