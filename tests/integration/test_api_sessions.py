"""The dashboard's sign-in (issue 14 part 6): a token traded for a signed, HttpOnly,
SameSite=Strict session cookie, over a real station runtime and real HTTP/WebSocket; and the
dashboard's files served from the same origin with no outside URL."""
import re

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from fleetd.api.app import create_app
from fleetd.dashboard import STATIC_DIR
from fleetd.security.api_sessions import COOKIE
from fleetd.security.api_users import UserStore

JSON = {"Content-Type": "application/json"}


def browser(rt) -> TestClient:
    return TestClient(create_app(rt), base_url="http://127.0.0.1")


def sign_in(client: TestClient, token: str):
    return client.post("/api/v1/session", json={"token": token}, headers=JSON)


def test_a_token_is_traded_for_a_session_cookie_that_does_what_the_token_does(rt):
    token = UserStore(rt.cfg.data_path()).add("alice", "operator")
    page = browser(rt)
    assert page.get("/api/v1/fleet").status_code == 401
    refused = sign_in(page, "not-a-token")
    assert refused.status_code == 401 and refused.json()["field"] == "body.token" and COOKIE not in page.cookies
    r = sign_in(page, token)
    assert r.status_code == 200 and r.json()["user"] == "alice" and r.json()["role"] == "operator"
    flags = r.headers["set-cookie"].lower()
    assert "httponly" in flags and "samesite=strict" in flags and "path=/api" in flags and "max-age=43200" in flags
    assert token not in r.headers["set-cookie"]                       # the cookie is not the token
    who = page.get("/api/v1/session").json()
    assert who["user"] == "alice" and who["expires_s"] == r.json()["expires_s"]
    assert page.get("/api/v1/fleet").status_code == 200              # the cookie alone
    assert page.post("/api/v1/mission/stop", headers=JSON).status_code == 200 and rt.station.safety.estop
    cookie = {"Cookie": f"{COOKIE}={page.cookies[COOKIE]}"}   # (the test client sends none on a WebSocket)
    with page.websocket_connect("ws://127.0.0.1/api/v1/stream", headers={"Origin": "http://127.0.0.1", **cookie}) as ws:
        assert "robots" in ws.receive_json()
    # the same cookie from a page of another site: refused (and a browser would not send it)
    assert page.post("/api/v1/mission/start", headers={**JSON, "Origin": "https://evil.example"}).status_code == 403
    with pytest.raises(WebSocketDisconnect) as closed:
        with page.websocket_connect("ws://127.0.0.1/api/v1/stream", headers={"Origin": "https://evil.example", **cookie}) as ws:
            ws.receive_json()
    assert closed.value.code == 1008
    # signing out clears it
    assert page.request("DELETE", "/api/v1/session", headers=JSON).status_code == 200
    assert page.get("/api/v1/fleet").status_code == 401


def test_a_session_ends_when_forged_when_the_user_is_remade_or_removed_and_outlives_a_restart(rt):
    users = UserStore(rt.cfg.data_path())
    token = users.add("bob", "viewer")
    page = browser(rt)
    sign_in(page, token)
    cookie = page.cookies[COOKIE]
    payload, signature = cookie.split(".")
    forged = browser(rt)
    forged.cookies.set(COOKIE, payload + "." + signature[::-1], domain="127.0.0.1", path="/api")
    assert forged.get("/api/v1/fleet").status_code == 401
    assert page.post("/api/v1/mission/start", headers=JSON).status_code == 403      # a viewer's session
    again = browser(rt)                                  # another app over the same data directory
    again.cookies.set(COOKIE, cookie, domain="127.0.0.1", path="/api")
    assert again.get("/api/v1/fleet").status_code == 200
    users.add("bob", "viewer")                           # a new token for bob: his sessions end
    assert page.get("/api/v1/fleet").status_code == 401
    sign_in(page, users.add("bob", "viewer"))
    assert page.get("/api/v1/fleet").status_code == 200
    users.remove("bob")
    assert page.get("/api/v1/fleet").status_code == 401


def test_the_dashboard_is_served_at_the_root_with_nothing_from_outside(rt):
    page = browser(rt)
    index = page.get("/")
    assert index.status_code == 200 and "app.js" in index.text and index.headers["content-type"].startswith("text/html")
    for name in ("app.js", "app.css", "images/layers.png"):
        assert page.get(f"/{name}").status_code == 200, name
    assert page.get("/", headers={"Host": "evil.example"}).status_code == 400       # the same Host rule
    for f in STATIC_DIR.rglob("*"):
        if f.suffix in (".js", ".css", ".html"):
            text = f.read_text()
            # what a browser would load: a script or image source, a stylesheet, a CSS url() or @import
            urls = set(re.findall(r"(?:<script[^>]*src|<link[^>]*href|<img[^>]*src)\s*=\s*[\"']?(https?:|//)", text)) | \
                set(re.findall(r"url\(\s*[\"']?(https?:|//)", text)) | set(re.findall(r"@import\s+[\"']?(https?:|//)", text))
            assert not urls, (f, urls)                   # no CDN, no outside font or stylesheet
