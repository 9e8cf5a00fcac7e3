"""`ApiGuard`: the checks every request passes before a route sees it (ASGI middleware).

1. ``Host`` must name the station (loopback, ``api.host``, ``api.allowed_hosts``): a page that
   rebinds its own DNS name to 127.0.0.1 sends its own name, and is refused (400).
2. ``Origin``, when sent (browsers send it on cross-site requests and on every WebSocket),
   must be one of those hosts too (403): another site's page cannot drive the API.
3. Every request other than GET/HEAD/OPTIONS must say ``Content-Type: application/json``, a
   bodiless POST included (415): a cross-site form or ``text/plain`` fetch cannot.
4. Under ``/api/v1``, a token (``Authorization: Bearer <token>``), or without one the browser
   session cookie the token was traded for (`fleetd.security.api_sessions`), of a user whose
   role allows it: a ``viewer`` reads and streams, an ``operator`` also commands (401 without a
   valid token, 403 with too small a role).  The documentation pages, the dashboard's files and
   ``/api/v1/session`` itself (where the token is traded) need none.  The user goes to the route
   as ``request.state.user``.

A cookie goes with every request to the station, so the cookie is SameSite=Strict (another
site's page does not send it), and 2. and 3. hold for it too: another site's page can neither
send a JSON body without the browser's CORS preflight (which fleetd never answers) nor open
the WebSocket with a foreign Origin.

A refused WebSocket is closed before it is accepted (code 1008).
"""
from __future__ import annotations

import json
import time
from http.cookies import CookieError, SimpleCookie
from urllib.parse import urlsplit

from fleetd.security.api_sessions import COOKIE, SessionSigner
from fleetd.security.api_users import UserStore

READS = {"GET", "HEAD", "OPTIONS"}
PROTECTED = "/api/v1"
OPEN = {("POST", "/api/v1/session"), ("DELETE", "/api/v1/session")}   # trading a token for a session, ending one


def _host_name(host: str) -> str:
    """``host[:port]`` or ``[v6]:port`` -> the name, lower-case."""
    host = host.strip().lower()
    if host.startswith("["):
        return host[1:host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


class ApiGuard:
    def __init__(self, app, hosts: tuple[str, ...], users: UserStore | None, sessions: SessionSigner | None = None):
        self.app = app
        self.hosts = {h.lower().strip("[]") for h in hosts}
        self.users = users           # None: authentication off
        self.sessions = sessions

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        refusal = self._refusal(scope)
        if refusal is None:
            return await self.app(scope, receive, send)
        status, code, message = refusal
        if scope["type"] == "websocket":
            await receive()                      # the websocket.connect
            await send({"type": "websocket.close", "code": 1008, "reason": f"{code}: {message}"[:120]})
            return
        body = json.dumps({"error": code, "message": message}).encode()
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
        if status == 401:
            headers.append((b"www-authenticate", b"Bearer"))
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body})

    def _refusal(self, scope) -> tuple[int, str, str] | None:
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        host = _host_name(headers.get("host", ""))
        if host not in self.hosts:
            return 400, "host_not_allowed", (f"Host {host or '(none)'!r} is not this station's; allowed: "
                                             f"{', '.join(sorted(self.hosts))} (api.allowed_hosts adds names)")
        origin = headers.get("origin")
        if origin is not None:
            name = urlsplit(origin).hostname if origin != "null" else None
            if name is None or name.lower() not in self.hosts:
                return 403, "origin_not_allowed", f"requests from pages of {origin!r} are refused"
        method = scope.get("method", "GET") if scope["type"] == "http" else "GET"
        if method not in READS:
            media = headers.get("content-type", "").split(";")[0].strip().lower()
            if media != "application/json":
                return 415, "unsupported_media_type", (f"{method} needs Content-Type: application/json "
                                                       f"(got {media or 'none'}), a request without a body too")
        path = scope.get("path", "")
        if self.users is None or not path.startswith(PROTECTED) or (method, path) in OPEN:
            return None
        auth = headers.get("authorization", "")
        scheme, _, token = auth.partition(" ")
        if auth:
            user = self.users.authenticate(token.strip()) if scheme.lower() == "bearer" and token.strip() else None
        else:
            user = self._session_user(headers.get("cookie", ""))
        if user is None:
            return 401, "unauthorized", ("a valid token is needed: Authorization: Bearer <token> "
                                         "(fleetd users add NAME --role viewer|operator makes one)")
        need = "viewer" if method in READS else "operator"
        if not user.may(need):
            return 403, "forbidden", f"user {user.name!r} is a {user.role}; this needs an {need}"
        scope.setdefault("state", {})["user"] = user
        return None

    def _session_user(self, cookie_header: str):
        if self.sessions is None or not cookie_header:
            return None
        try:
            morsel = SimpleCookie(cookie_header).get(COOKIE)
        except CookieError:
            return None
        found = self.sessions.verify(morsel.value, time.time()) if morsel is not None else None
        return found[0] if found else None
