"""pymavlink in MAVLink 2 mode, imported in one place for the agent and the station, and
MAVLink 2 signing keys.

pymavlink picks the protocol version from ``MAVLINK20`` at import time, so every module
that needs MAVLink imports it from here (lazily on a board: only the ``mavlink`` driver does).
"""
from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

__all__ = ["mav", "mavutil", "load_signing_key"]


def load_signing_key(path: str | Path) -> bytes:
    """A signing key file: 32 raw bytes, or 64 hex characters."""
    data = Path(path).read_bytes()
    if len(data) == 32:
        return data
    text = data.decode(errors="replace").strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != 32:
        raise ValueError(f"{path}: a MAVLink signing key is 32 bytes (raw) or 64 hex characters")
    return key
