"""Draining a simulated vehicle's MAVLink link: every message waiting, each to its handler.

A corrupt datagram, a BAD_DATA frame or a handler that fails is counted and skipped: a bad
message never stops a simulated vehicle (`MavlinkVehicle`, `MavlinkRover`).
"""
from __future__ import annotations

import logging
from typing import Callable

log = logging.getLogger(__name__)


def drain(conn, handle: Callable[[object], None]) -> int:
    """Hand every message waiting on ``conn`` to ``handle``; returns how many were bad."""
    bad = 0
    while True:
        try:
            msg = conn.recv_match(blocking=False)
        except Exception as exc:       # a corrupt datagram
            bad += 1
            log.debug("bad datagram: %s", exc)
            continue
        if msg is None:
            return bad
        if msg.get_type() == "BAD_DATA":
            bad += 1
            continue
        try:
            handle(msg)
        except Exception:
            bad += 1
            log.exception("could not handle %s", msg.get_type())
