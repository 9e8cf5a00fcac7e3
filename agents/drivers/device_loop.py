"""`DeviceLoop`: one hardware device served on its own thread, and its `FaultLatch`.

A device driver subclasses `DeviceLoop` with ``open`` (connect, configure), ``cycle``
(one exchange: send the latest command, read what is new) and ``close_device``.  The loop
calls ``cycle`` every ``period_s``; an exception from ``open`` or ``cycle`` is the device's
fault: the port is closed and opened again every ``retry_s``.  The agent's loop never waits
on a device: it only takes what the device thread left.

A fault is latched: once a device that had worked failed, the driver reports it until the
operator's rejoin (`RobotDriver.reclaim`), even after the device came back, so that a robot
whose motor board was unplugged and plugged in again does not drive off by itself.  A
device not up yet since the start (gpsd starting after the agent) is reported while it
lasts, and not latched.
"""
from __future__ import annotations

import logging
import threading

log = logging.getLogger(__name__)


class DeviceFault(Exception):
    """The device cannot be used now; the message says why, for the operator."""


def describe(exc: BaseException) -> str:
    """A device's exception in the operator's words."""
    if isinstance(exc, DeviceFault):
        return str(exc)
    text = str(exc)
    if isinstance(exc, OSError) or type(exc).__name__ in ("SerialException", "CommunicationError"):
        if "No such file" in text or "could not open" in text:
            return "not connected (the port is missing: unplugged?)"
        return f"connection lost ({text})"
    return f"{type(exc).__name__}: {text}"


class FaultLatch:
    def __init__(self, device: str):
        self.device = device
        self._lock = threading.Lock()
        self._now: str | None = None          # the condition, while it lasts
        self._latched: str | None = None      # the last fault, until reclaimed
        self._worked = False                  # the device has worked since the start

    def set(self, why: str) -> None:
        with self._lock:
            if self._now != why:
                log.warning("%s: %s", self.device, why)
            self._now = why
            if self._worked:
                self._latched = why

    def clear(self) -> None:
        """The device works (now): the condition is over; a latched fault stays."""
        with self._lock:
            self._now = None
            self._worked = True

    @property
    def active(self) -> bool:
        return self._now is not None

    @property
    def text(self) -> str | None:
        """The fault to report, or None when the device works and nothing is latched."""
        with self._lock:
            if self._now is not None:
                return f"{self.device}: {self._now}" if self._worked else f"{self.device}: not up yet: {self._now}"
            if self._latched is not None:
                return f"{self.device}: back after '{self._latched}', held for the operator's rejoin"
            return None

    def reclaim(self, force: bool = False) -> bool:
        """Forget the latched fault if the device works now (or ``force``: the driver is about to
        put right what the fault was, e.g. set the vehicle's mode again); False if it is still faulty."""
        with self._lock:
            if self._now is not None and not force:
                return False
            self._now = None
            self._latched = None
            return True


class DeviceLoop:
    """Base of a device served on its own thread (see the module's docstring)."""

    def __init__(self, device: str, period_s: float, retry_s: float = 1.0):
        self.fault = FaultLatch(device)
        self.period_s = period_s
        self.retry_s = retry_s
        self.is_open = False
        self._reported = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=device, daemon=True)

    # -- for subclasses --
    def open(self) -> None:
        raise NotImplementedError

    def cycle(self) -> None:
        raise NotImplementedError

    def close_device(self) -> None:
        raise NotImplementedError

    def on_stop(self) -> None:
        """Called on the device thread before it closes the port (stop the motors, the scan)."""

    def delivering(self) -> bool:
        """Whether the device gives what it is for since it was opened (a lidar: a scan).  Until
        then a cycle that raised nothing does not count as the device working (`FaultLatch`)."""
        return True

    def report(self, why: str) -> None:
        """A fault found by ``cycle`` that does not need the port reopened (the vehicle changed
        its mode): it lasts while ``cycle`` reports it."""
        self._reported = True
        self.fault.set(why)

    # -- the loop --
    def start(self) -> "DeviceLoop":
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                if not self.is_open:
                    self.is_open = True           # close_device undoes a half-done open too
                    self.open()
                self._reported = False
                self.cycle()
                if not self._reported and self.delivering():
                    self.fault.clear()
                wait = self.period_s
            except Exception as exc:              # a device fault: say why, reopen later
                self.fault.set(describe(exc))
                self._close_quietly()
                wait = self.retry_s
            self._stop.wait(wait)
        try:
            if self.is_open:
                self.on_stop()
        except Exception as exc:
            log.warning("%s: could not stop cleanly: %s", self.fault.device, exc)
        self._close_quietly()

    def _close_quietly(self) -> None:
        if not self.is_open:
            return
        self.is_open = False
        try:
            self.close_device()
        except Exception as exc:
            log.debug("%s: close: %s", self.fault.device, exc)

    def stop(self, timeout_s: float = 3.0) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
