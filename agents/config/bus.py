"""The ``[bus]`` table of every process's config: Zenoh mode, endpoints, scouting and security
(mutual TLS and access control; docs/security.md)."""
from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator

from agents.config.loading import FrozenConfig


class BusTls(FrozenConfig):
    """``[bus.tls]``: mutual TLS on every link.  Each process holds a certificate signed by the
    fleet's CA; its common name is the process's identity on the bus (``station``, ``sim``,
    ``drone``, ``observer`` or a robot's id), which `BusAccess` grants keys to.  Paths are PEM
    files; a peer whose certificate the CA did not sign cannot open a link."""

    root_ca_certificate: str
    certificate: str
    private_key: str

    @field_validator("root_ca_certificate", "certificate", "private_key")
    @classmethod
    def _readable(cls, path: str) -> str:
        if not Path(path).is_file():
            raise ValueError(f"no such file: {path}")
        return path


class BusAccess(FrozenConfig):
    """``[bus.access]``: Zenoh access control, enforced by every process on what it receives:
    only the station may publish robot commands, the group command, the heartbeat and the
    fixes; only the simulator its clock and sensors; a robot only its own keys (``robots``:
    the fleet's robot ids, each the common name of its agent's certificate).  Needs ``[bus.tls]``."""

    robots: tuple[str, ...] = Field(min_length=1, max_length=256)
    # The common name of each member's certificate when it is not the identity itself: a deployed
    # fleet's certificates carry a generation (``r2@3``), so a rotated or revoked board's old
    # certificate names no member (`fleetd.deploy.credentials`).  A member left out of
    # ``robots`` (and of the services) has no rights at all.
    certificate_names: dict[str, str] = Field(default_factory=dict, max_length=300)

    @field_validator("robots")
    @classmethod
    def _ids(cls, robots: tuple[str, ...]) -> tuple[str, ...]:
        from agents.wire.keys import FleetKeys

        for rid in robots:
            FleetKeys("x").robot_cmd(rid)     # names the bad id
        if len(set(robots)) != len(robots):
            raise ValueError("robot ids repeat")
        return robots

    @model_validator(mode="after")
    def _one_name_each(self) -> "BusAccess":
        names = list(self.certificate_names.values())
        if len(set(names)) != len(names):
            raise ValueError("certificate_names: two identities share a certificate name")
        return self

    def common_name(self, identity: str) -> str:
        """The certificate common name that speaks as ``identity``."""
        return self.certificate_names.get(identity, identity)


class BusConfig(FrozenConfig):
    """``[bus]`` table of every process's config."""

    mode: Literal["peer", "client", "router"] = "peer"
    # Zenoh endpoints such as "tcp/127.0.0.1:7447" ("tls/..." with [bus.tls]).
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    gossip_scouting: bool = False
    fleet: str = Field(default="default", pattern=r"^[A-Za-z0-9_\-]+$")
    tls: BusTls | None = None
    access: BusAccess | None = None

    @model_validator(mode="after")
    def _secure_links(self) -> "BusConfig":
        if self.access is not None and self.tls is None:
            raise ValueError("bus.access needs bus.tls: identities come from the certificates")
        if self.access is not None and self.mode == "client":
            # a client sees everything its router relays as the router's: the router enforces the
            # policy on what each client sends, by the client's certificate
            raise ValueError("bus.access is enforced by the router a client connects to: leave it out of a "
                             "client's config (mode = \"client\")")
        if self.tls is not None:
            plain = [e for e in self.listen + self.connect if not e.startswith("tls/")]
            if plain:
                raise ValueError(f"with bus.tls every endpoint must be tls/HOST:PORT; not: {', '.join(plain)}")
        return self

    @property
    def secure(self) -> bool:
        """Mutual TLS, and the access policy enforced here or (a client) by the router."""
        return self.tls is not None and (self.access is not None or self.mode == "client")
