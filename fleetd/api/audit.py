"""`AuditTrail`: every API request that commands something, into the recording's audit log.

An ASGI middleware outside `fleetd.api.guard.ApiGuard`, so refused requests are in it too:
who (the user the guard found, or none), the method and path, the JSON body (up to
``MAX_BODY`` bytes), the status, and the answer's error code and message when refused.
Reads (GET, HEAD, OPTIONS) and the session exchange (which carries a token) are not kept.
"""
from __future__ import annotations

import json

READS = {"GET", "HEAD", "OPTIONS"}
MAX_BODY = 16 * 1024
PRIVATE = {"/api/v1/session"}          # its body is a token


class AuditTrail:
    def __init__(self, app, rt):
        self.app = app
        self.rt = rt

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope.get("method") in READS or self.rt.recorder is None \
                or not scope.get("path", "").startswith("/api/v1"):
            return await self.app(scope, receive, send)
        body = bytearray()
        answer = bytearray()
        status = [0]

        async def receive_kept():
            message = await receive()
            if message["type"] == "http.request" and len(body) < MAX_BODY:
                body.extend(message.get("body", b"")[:MAX_BODY - len(body)])
            return message

        async def send_kept(message):
            if message["type"] == "http.response.start":
                status[0] = message["status"]
            elif message["type"] == "http.response.body" and status[0] >= 400 and len(answer) < MAX_BODY:
                answer.extend(message.get("body", b"")[:MAX_BODY - len(answer)])
            await send(message)

        try:
            await self.app(scope, receive_kept, send_kept)
        finally:
            self._keep(scope, bytes(body), status[0], bytes(answer))

    def _keep(self, scope, body: bytes, status: int, answer: bytes) -> None:
        path = scope.get("path", "")
        user = scope.get("state", {}).get("user")
        try:
            parsed = None if path in PRIVATE else (json.loads(body) if body else None)
        except (ValueError, UnicodeDecodeError):
            parsed = body[:200].decode("utf-8", "replace")
        try:
            reply = json.loads(answer) if answer else None
        except (ValueError, UnicodeDecodeError):
            reply = None
        self.rt.recorder.audit(self.rt.now(), getattr(user, "name", None), getattr(user, "role", None),
                               scope.get("method", ""), path, parsed, status, reply)
