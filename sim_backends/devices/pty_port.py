"""`PtyPort`: a device's serial cable, emulated by a pseudo-terminal.

The device side holds the pty's master; a driver opens the slave by the stable path
``link`` (a symlink, as udev gives a USB device a fixed name), exactly as it would open
``/dev/ttyACM0``.  ``unplug`` closes the pty (the driver's next read or write fails, as
when a USB cable is pulled); ``replug`` makes a new one behind the same path.
"""
from __future__ import annotations

import os
import pty
import select
import threading
import tty
from pathlib import Path


class PtyPort:
    def __init__(self, link: str | Path):
        self.link = Path(link)
        self._lock = threading.Lock()
        self._master: int | None = None
        self._slave: int | None = None
        self.replug()

    @property
    def plugged(self) -> bool:
        return self._master is not None

    def replug(self) -> None:
        """A new pty behind ``link`` (the device plugged in)."""
        with self._lock:
            self._close()
            master, slave = pty.openpty()
            tty.setraw(slave)            # no echo, no line discipline: bytes as on a UART
            self._master, self._slave = master, slave
            tmp = self.link.with_name(self.link.name + ".new")
            tmp.unlink(missing_ok=True)
            tmp.symlink_to(os.ttyname(slave))
            tmp.replace(self.link)

    def unplug(self) -> None:
        """Close the pty: the driver's open port now fails, and ``link`` is gone."""
        with self._lock:
            self._close()
            self.link.unlink(missing_ok=True)

    def _close(self) -> None:
        for fd in (self._master, self._slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._master = self._slave = None

    def read(self, timeout_s: float) -> bytes:
        """What the driver wrote, waiting up to ``timeout_s``; b"" if nothing (or unplugged)."""
        fd = self._master
        if fd is None:
            threading.Event().wait(timeout_s)
            return b""
        try:
            ready, _, _ = select.select([fd], [], [], timeout_s)
            return os.read(fd, 4096) if ready else b""
        except (OSError, ValueError):
            return b""

    def write(self, data: bytes) -> None:
        fd = self._master
        if fd is None:
            return
        try:
            os.write(fd, data)
        except OSError:
            pass

    def close(self) -> None:
        self.unplug()
        self.link.unlink(missing_ok=True)


class PtyDevice:
    """Base of an emulated device: its `PtyPort` and the thread that serves it (``_serve``)."""

    def __init__(self, port: PtyPort, name: str):
        self.port = port
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=name, daemon=True)

    def _serve(self) -> None:
        raise NotImplementedError

    def start(self):
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.port.close()
