"""The ``[bus]`` table of every process's config: Zenoh mode, endpoints and scouting (docs/wire.md)."""
from __future__ import annotations

from typing import Literal

from pydantic import Field

from agents.config.loading import FrozenConfig


class BusConfig(FrozenConfig):
    """``[bus]`` table of every process's config."""

    mode: Literal["peer", "client", "router"] = "peer"
    # Zenoh endpoints such as "tcp/127.0.0.1:7447".
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    gossip_scouting: bool = False
    fleet: str = Field(default="default", pattern=r"^[A-Za-z0-9_\-]+$")
