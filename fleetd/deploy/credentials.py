"""A deployed fleet's bus credentials: the fleet's CA (made once, kept on the machine that
deploys), one certificate per member, and which generation of each member's certificate is
the valid one (``members.json``).

A member's certificate names its identity and generation, ``<id>@<n>`` (common name); the
station's access policy grants an identity's rights to that one name only
(`agents.config.bus.BusAccess.certificate_names`).  So:

* **rotate** a board's credentials: a new key and certificate ``r2@4`` go to r2's board, the
  station's policy names ``r2@4``; ``r2@3``, wherever a copy of it is, is worth nothing;
* **revoke** a stolen board: its identity's certificate names nothing in the policy: the board
  may still open a TLS link to the router (its certificate is signed by the CA) and can then
  neither send nor receive anything.  Deploying that robot id again on a new board issues a
  new generation.

Keys are written mode 0600 in a 0700 directory; ``ca.key`` never leaves it.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from agents.transport.access import OBSERVER, STATION
from fleetd.security.bus_credentials import BusCredentials, Member

REGISTRY = "members.json"


@dataclass(frozen=True)
class Issued:
    """One identity's valid certificate."""

    identity: str
    generation: int
    member: Member

    @property
    def common_name(self) -> str:
        return f"{self.identity}@{self.generation}"


class FleetCredentials:
    """The deploy's credentials directory (``<state>/credentials``)."""

    def __init__(self, directory: str | Path):
        self.store = BusCredentials(directory)
        self.dir = Path(directory)

    def _registry(self) -> dict:
        try:
            return json.loads((self.dir / REGISTRY).read_text())
        except FileNotFoundError:
            return {"members": {}, "revoked": {}}

    def _save(self, reg: dict) -> None:
        tmp = self.dir / (REGISTRY + ".tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            json.dump(reg, f, indent=2, sort_keys=True)
        os.replace(tmp, self.dir / REGISTRY)

    def ensure(self, identities: list[str], reissue: tuple[str, ...] = ()) -> tuple[list[str], dict[str, Issued]]:
        """The CA (made if there is none) and a valid certificate for each of ``identities``
        (issued where missing).  A revoked identity is issued again (a new generation) only when
        it is in ``reissue``: a deploy never hands a stolen board's robot id out by itself.
        Returns (the identities issued now, every identity's valid certificate)."""
        if not self.store.has_ca():
            self.store.create_ca()
        reg = self._registry()
        made = []
        for ident in [STATION, OBSERVER, *identities]:
            if ident in reg["revoked"] and ident not in reg["members"] and ident not in reissue:
                continue
            entry = reg["members"].get(ident)
            if entry is None or not self.store.member(ident).private_key.is_file():
                self._issue(reg, ident)
                made.append(ident)
        self._save(reg)
        return made, self.issued()

    def _issue(self, reg: dict, identity: str) -> None:
        last = max(reg["members"].get(identity, {}).get("generation", 0), reg["revoked"].get(identity, 0))
        generation = last + 1
        self.store.add(identity, common_name=f"{identity}@{generation}")
        reg["members"][identity] = {"generation": generation}

    def rotate(self, identity: str) -> Issued:
        """A new key and certificate for ``identity`` (its old one names nothing once the station
        has the new policy)."""
        reg = self._registry()
        if identity not in reg["members"]:
            raise ValueError(f"{identity!r} has no credentials to rotate (known: {', '.join(sorted(reg['members']))})")
        self._issue(reg, identity)
        self._save(reg)
        return self.issued()[identity]

    def revoke(self, identity: str) -> int:
        """Take ``identity``'s certificate out of the fleet: its files are deleted here and the
        station's policy names none for it.  Returns the revoked generation."""
        reg = self._registry()
        entry = reg["members"].pop(identity, None)
        if entry is None:
            raise ValueError(f"{identity!r} has no valid credentials (known: {', '.join(sorted(reg['members']))})")
        reg["revoked"][identity] = entry["generation"]
        m = self.store.member(identity)
        for path in (m.certificate, m.private_key):
            path.unlink(missing_ok=True)
        self._save(reg)
        return entry["generation"]

    def revoked(self) -> dict[str, int]:
        """Identity -> its last revoked generation, for those revoked and not issued since."""
        reg = self._registry()
        return {i: g for i, g in reg["revoked"].items() if i not in reg["members"]}

    def issued(self) -> dict[str, Issued]:
        reg = self._registry()
        return {i: Issued(i, e["generation"], self.store.member(i)) for i, e in sorted(reg["members"].items())}
