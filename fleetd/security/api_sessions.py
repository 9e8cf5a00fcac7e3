"""Browser sessions: a signed cookie in place of the token, for the dashboard.

A browser cannot put a token on a WebSocket, and a token kept in a page's storage is open to
any script that runs in it.  So the dashboard trades the token once (``POST /api/v1/session``)
for a cookie ``fleetd_session``: HttpOnly (no script reads it), SameSite=Strict (no other
site's page sends it), Path=/api, with the session's end as Max-Age.

The cookie is ``<payload>.<signature>``: the payload names the user, the session's end (Unix
seconds) and the first 16 hex digits of the user's token hash; the signature is an HMAC-SHA256
under a key of 32 random bytes kept in ``<data_dir>/session.key`` (mode 0600).  Nothing is
stored per session, so sessions outlive a fleetd restart; a user removed, or given a new token
(`fleetd users add` again), loses every session at once; deleting the key ends all of them.
"""
from __future__ import annotations

import base64
import hashlib
import hmac
import json
import os
import secrets
from pathlib import Path

from fleetd.security.api_users import User, UserStore

COOKIE = "fleetd_session"
KEY_FILE = "session.key"


def _b64(data: bytes) -> str:
    return base64.urlsafe_b64encode(data).rstrip(b"=").decode()


def _unb64(text: str) -> bytes:
    return base64.urlsafe_b64decode(text + "=" * (-len(text) % 4))


class SessionSigner:
    def __init__(self, data_dir: str | Path, users: UserStore):
        self.key_path = Path(data_dir) / KEY_FILE
        self.users = users
        self._key: bytes | None = None

    def _signing_key(self) -> bytes:
        if self._key is None:
            try:
                self._key = bytes.fromhex(self.key_path.read_text().strip())
            except FileNotFoundError:
                self.key_path.parent.mkdir(parents=True, exist_ok=True)
                key = secrets.token_bytes(32)
                fd = os.open(self.key_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
                with os.fdopen(fd, "w") as f:
                    f.write(key.hex())
                self._key = key
        return self._key

    def _sign(self, payload: str) -> str:
        return _b64(hmac.new(self._signing_key(), payload.encode(), hashlib.sha256).digest())

    def issue(self, user: User, now_s: float, lifetime_s: float) -> tuple[str, float]:
        """A cookie value for ``user`` and the session's end (Unix s)."""
        expires = float(int(now_s + lifetime_s))
        payload = _b64(json.dumps({"u": user.name, "exp": expires, "t": user.token_sha256[:16]}).encode())
        return f"{payload}.{self._sign(payload)}", expires

    def verify(self, value: str, now_s: float) -> tuple[User, float] | None:
        """The user a cookie value stands for and its end, or None (forged, expired, user gone or re-made)."""
        payload, _, signature = value.partition(".")
        if not payload or not signature or not hmac.compare_digest(signature, self._sign(payload)):
            return None
        try:
            claims = json.loads(_unb64(payload))
            name, expires, token = str(claims["u"]), float(claims["exp"]), str(claims["t"])
        except (ValueError, KeyError, TypeError):
            return None
        if expires <= now_s:
            return None
        user = next((u for u in self.users.users() if u.name == name), None)
        if user is None or not hmac.compare_digest(user.token_sha256[:16], token):
            return None
        return user, expires
