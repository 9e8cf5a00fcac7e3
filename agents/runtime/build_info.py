"""This installation's build: the fleetd distribution's version, as every process reports it
(the agent on the bus, the station in its API)."""
from __future__ import annotations

from functools import lru_cache
from importlib import metadata


@lru_cache(maxsize=1)
def installed_version() -> str:
    """The installed ``fleetd`` distribution's version (PEP 440); ``"unknown"`` when run from
    sources that were never installed."""
    try:
        return metadata.version("fleetd")
    except metadata.PackageNotFoundError:
        return "unknown"
