"""Clocks a runtime steps its components on: the wall clock, or the simulator's clock from the bus.

Components never read a clock; runtimes pass ``now`` in.  ``wait_until`` lets a loop tick
at a fixed rate in whichever time the fleet runs on.
"""
from __future__ import annotations

import threading
import time
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float: ...

    def wait_until(self, t: float, stop: threading.Event) -> bool:
        """Block until ``now() >= t``; False if ``stop`` was set first."""
        ...


class WallClock:
    """UTC epoch seconds (boards are expected to run NTP)."""

    def now(self) -> float:
        return time.time()

    def wait_until(self, t: float, stop: threading.Event) -> bool:
        while not stop.is_set():
            remaining = t - time.time()
            if remaining <= 0:
                return True
            stop.wait(min(remaining, 0.05))
        return False


class BusClock:
    """The simulator's clock as last heard on the bus (`agents.wire.SimClock`)."""

    def __init__(self) -> None:
        self._t: float | None = None
        self._cond = threading.Condition()

    def update(self, stamp_s: float) -> None:
        with self._cond:
            if self._t is None or stamp_s > self._t:
                self._t = stamp_s
                self._cond.notify_all()

    @property
    def started(self) -> bool:
        return self._t is not None

    def now(self) -> float:
        return self._t if self._t is not None else 0.0

    def wait_until(self, t: float, stop: threading.Event) -> bool:
        with self._cond:
            while not stop.is_set():
                if self._t is not None and self._t >= t:
                    return True
                self._cond.wait(0.05)
        return False
