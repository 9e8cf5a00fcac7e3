"""Shared fixtures: free loopback ports, real Zenoh buses, the shared test data."""
from __future__ import annotations

import socket
import threading
import time
from pathlib import Path
from typing import Callable

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"

_port_lock = threading.Lock()
_next_port = [20000 + (int(time.time() * 1000) % 20000)]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with _port_lock:
        while True:
            port = _next_port[0]
            _next_port[0] = 20000 + (port - 20000 + 1) % 30000
            with socket.socket() as s:
                try:
                    s.bind(("127.0.0.1", port))
                except OSError:
                    continue
                return port


def wait_for(predicate: Callable[[], object], timeout_s: float, what: str, poll_s: float = 0.02):
    """Poll ``predicate`` until it returns a truthy value; fail naming ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(poll_s)


@pytest.fixture
def bus_mesh():
    """Factory of `Bus` objects on loopback that all connect to each other (peer mode, no scouting)."""
    from agents.bus import Bus, BusConfig

    buses: list[Bus] = []
    endpoints: list[str] = []

    def make(fleet: str = "test") -> Bus:
        ep = f"tcp/127.0.0.1:{free_port()}"
        bus = Bus(BusConfig(fleet=fleet, listen=(ep,), connect=tuple(endpoints)))
        endpoints.append(ep)
        buses.append(bus)
        return bus

    yield make
    for bus in reversed(buses):
        bus.close()


@pytest.fixture
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.skip(f"test data folder {SHARED_DATA} is absent (it lives in ../shared/data beside the project)")
    return SHARED_DATA
