"""The API's users: a name, a role and the SHA-256 of a random token (the token itself is
shown once, when made, and never stored).  A JSON file written atomically, mode 0600.

Roles: ``viewer`` reads the API and the stream; ``operator`` also commands (every POST).
Tokens are 32 random bytes (URL-safe base64), so a fast hash is enough: there is nothing to
guess from it.
"""
from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

ROLES = ("viewer", "operator")
USERS_FILE = "users.json"


@dataclass(frozen=True)
class User:
    name: str
    role: str
    token_sha256: str

    def may(self, role: str) -> bool:
        """Whether this user holds ``role`` (an operator may do what a viewer may)."""
        return ROLES.index(self.role) >= ROLES.index(role)


def _digest(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


class UserStore:
    """``<data_dir>/users.json``: re-read when it changes on disk (``fleetd users`` while running)."""

    def __init__(self, data_dir: str | Path):
        self.path = Path(data_dir) / USERS_FILE
        self._users: dict[str, User] = {}
        self._stamp: tuple[int, int] | None = None

    def exists(self) -> bool:
        return self.path.is_file()

    def users(self) -> list[User]:
        self._reload()
        return sorted(self._users.values(), key=lambda u: u.name)

    def _reload(self) -> None:
        try:
            st = self.path.stat()
        except FileNotFoundError:
            self._users, self._stamp = {}, None
            return
        stamp = (st.st_mtime_ns, st.st_size)
        if stamp == self._stamp:
            return
        try:
            raw = json.loads(self.path.read_text())
            users = {u["name"]: User(u["name"], u["role"], u["token_sha256"]) for u in raw["users"]}
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{self.path}: not a users file ({exc}); remove it and add users again with `fleetd users`") from None
        self._users, self._stamp = users, stamp

    def authenticate(self, token: str) -> User | None:
        """The user whose token this is, or None (compared in constant time)."""
        self._reload()
        digest = _digest(token)
        found = None
        for user in self._users.values():
            if hmac.compare_digest(user.token_sha256, digest):
                found = user
        return found

    def add(self, name: str, role: str) -> str:
        """Make (or remake) ``name`` with ``role``; returns the new token, the only time it is seen."""
        if role not in ROLES:
            raise ValueError(f"role {role!r}: one of {', '.join(ROLES)}")
        if not name or len(name) > 64 or not name.replace("-", "").replace("_", "").isalnum():
            raise ValueError(f"user name {name!r}: 1-64 letters, digits, - or _")
        token = secrets.token_urlsafe(32)
        self._reload()
        users = dict(self._users)
        users[name] = User(name, role, _digest(token))
        self._write(users)
        return token

    def remove(self, name: str) -> bool:
        self._reload()
        if name not in self._users:
            return False
        users = dict(self._users)
        del users[name]
        self._write(users)
        return True

    def _write(self, users: dict[str, User]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            json.dump({"users": [u.__dict__ for u in sorted(users.values(), key=lambda u: u.name)]}, f, indent=1)
        os.replace(tmp, self.path)
        self._stamp = None
        self._reload()
