"""systemd's service notification protocol (sd_notify(3)), for units of ``Type=notify``.

The agent says READY once its bus is open and its loop runs, and pets the watchdog from the
control loop itself (``WATCHDOG=1`` at most every half of ``WATCHDOG_USEC``), so a loop that
hangs stops the pings and systemd restarts the service after ``WatchdogSec``.  Outside
systemd (``NOTIFY_SOCKET`` unset) every call does nothing.

The protocol is one datagram of ``KEY=value`` lines to the Unix socket named by
``NOTIFY_SOCKET`` (a leading ``@`` names an abstract socket).
"""
from __future__ import annotations

import logging
import os
import socket
import time

log = logging.getLogger(__name__)


class ServiceNotifier:
    """Notifications to the service manager named by ``environ`` (default: this process's)."""

    def __init__(self, environ: dict[str, str] | None = None):
        env = os.environ if environ is None else environ
        path = env.get("NOTIFY_SOCKET", "")
        self._address = ("\0" + path[1:]) if path.startswith("@") else path
        usec = env.get("WATCHDOG_USEC", "")
        pid = env.get("WATCHDOG_PID", "")
        mine = not pid or pid == str(os.getpid())
        # pet twice per watchdog period, as sd_watchdog_enabled(3) advises
        self.watchdog_period_s = int(usec) / 2e6 if usec.isdigit() and int(usec) > 0 and mine else None
        self._sock: socket.socket | None = None
        self._last_pet = float("-inf")
        if self._address:
            self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)

    @property
    def enabled(self) -> bool:
        return self._sock is not None

    def notify(self, **fields: str) -> None:
        """Send ``KEY=value`` lines, e.g. ``notify(READY="1", STATUS="running")``."""
        if self._sock is None:
            return
        msg = "\n".join(f"{k}={v}" for k, v in fields.items()).encode()
        try:
            self._sock.sendto(msg, self._address)
        except OSError as exc:     # the manager went away: nothing to tell
            log.debug("sd_notify failed: %s", exc)

    def ready(self, status: str) -> None:
        self.notify(READY="1", STATUS=status)

    def status(self, status: str) -> None:
        self.notify(STATUS=status)

    def pet(self) -> None:
        """``WATCHDOG=1``, at most twice per watchdog period (monotonic time)."""
        if self.watchdog_period_s is None:
            return
        now = time.monotonic()
        if now - self._last_pet >= self.watchdog_period_s:
            self._last_pet = now
            self.notify(WATCHDOG="1")

    def stopping(self) -> None:
        self.notify(STOPPING="1")

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None
