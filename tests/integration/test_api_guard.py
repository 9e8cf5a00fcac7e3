"""Issue 13 part 4: the API against a malicious web page and an unauthenticated caller, over a
real station runtime.  Each attack of the issue must fail to do harm: the bodiless cross-site
POST, the rebinding Host, the foreign Origin on the WebSocket, a viewer commanding, no token."""
import json
import stat

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from agents.config.loading import ConfigError, parse_config
from fleetd.api.app import create_app
from fleetd.config import StationConfig
from fleetd.security.api_users import UserStore
from tests.conftest import api_client


def test_without_a_valid_token_nothing_but_the_documentation_answers(rt):
    anonymous = TestClient(create_app(rt), base_url="http://127.0.0.1")
    r = anonymous.get("/api/v1/fleet")
    assert r.status_code == 401 and r.json()["error"] == "unauthorized" and r.headers["www-authenticate"] == "Bearer"
    bad = anonymous.get("/api/v1/fleet", headers={"Authorization": "Bearer not-a-token"})
    assert bad.status_code == 401
    r = anonymous.post("/api/v1/mission/stop", headers={"Content-Type": "application/json"})
    assert r.status_code == 401 and rt.station.safety.estop is False
    assert anonymous.get("/openapi.json").status_code == 200


def test_a_viewer_reads_and_streams_but_cannot_command(rt):
    viewer = api_client(rt, "viewer")
    assert viewer.get("/api/v1/mission").status_code == 200
    with viewer.websocket_connect("ws://127.0.0.1/api/v1/stream") as ws:
        assert "robots" in json.loads(ws.receive_text())
    r = viewer.post("/api/v1/mission/stop")
    assert r.status_code == 403 and r.json()["error"] == "forbidden" and rt.station.safety.estop is False
    assert api_client(rt).post("/api/v1/mission/stop").status_code == 200 and rt.station.safety.estop


def test_a_cross_site_page_cannot_command(rt):
    """The bodiless POSTs had passed cross-site as text/plain (no preflight); a page's Origin and
    a rebound DNS name (its own Host) are refused too, and so is a foreign page's WebSocket."""
    op = api_client(rt)
    for headers in ({"Content-Type": "text/plain"}, {"Content-Type": "application/x-www-form-urlencoded"}):
        r = op.post("/api/v1/mission/stop", headers=headers)
        assert r.status_code == 415 and r.json()["error"] == "unsupported_media_type"
    bare = TestClient(create_app(rt), base_url="http://127.0.0.1", headers={"Authorization": op.headers["Authorization"]})
    assert bare.post("/api/v1/mission/stop").status_code == 415          # no Content-Type at all
    r = op.post("/api/v1/mission/stop", headers={"Origin": "http://evil.example"})
    assert r.status_code == 403 and r.json()["error"] == "origin_not_allowed"
    r = op.get("/api/v1/fleet", headers={"Host": "evil.example:8080"})
    assert r.status_code == 400 and r.json()["error"] == "host_not_allowed"
    assert rt.station.safety.estop is False
    with pytest.raises(WebSocketDisconnect) as closed:
        with op.websocket_connect("ws://127.0.0.1/api/v1/stream", headers={"Origin": "https://evil.example"}) as ws:
            ws.receive_text()
    assert closed.value.code == 1008
    # the station's own pages and tools pass
    assert op.get("/api/v1/fleet", headers={"Origin": "http://127.0.0.1:8080", "Host": "localhost:8080"}).status_code == 200


def test_tokens_are_stored_hashed_and_the_network_needs_auth(tmp_path):
    store = UserStore(tmp_path)
    token = store.add("ops", "operator")
    text = store.path.read_text()
    assert token not in text and stat.S_IMODE(store.path.stat().st_mode) == 0o600
    assert store.authenticate(token).role == "operator" and store.authenticate(token + "x") is None
    assert store.remove("ops") and store.authenticate(token) is None
    with pytest.raises(ConfigError, match="api.host = '0.0.0.0' without authentication"):
        parse_config({"api": {"host": "0.0.0.0", "auth": {"enabled": False}}}, StationConfig)
    assert "station.local" in parse_config({"api": {"host": "0.0.0.0", "allowed_hosts": ["station.local"]}},
                                           StationConfig).api.hosts()
