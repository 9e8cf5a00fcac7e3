"""pymavlink in MAVLink 2 mode, imported in one place.

pymavlink picks the protocol version from ``MAVLINK20`` at import time, so every module
that needs MAVLink imports it from here.
"""
from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

__all__ = ["mav", "mavutil"]
