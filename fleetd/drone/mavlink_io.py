"""pymavlink in MAVLink 2 mode (see `agents.drivers.mavlink_io`, the one place it is imported)."""
from __future__ import annotations

from agents.drivers.mavlink_io import mav, mavutil

__all__ = ["mav", "mavutil"]
