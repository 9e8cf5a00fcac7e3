"""Shared fixtures: free loopback ports, real Zenoh buses, the shared test data."""
from __future__ import annotations

import os
import socket
import threading
import time
from pathlib import Path
from typing import Callable

import pytest

ROOT = Path(__file__).resolve().parents[1]
# The agent in an arm64 root filesystem takes minutes: only `make test-arm` runs it (tests/arm).
collect_ignore = [] if os.environ.get("FLEETD_TEST_ARM") else ["arm"]
# Reference data made by others (README, "Tests"): ../shared/data beside the checkout, or $FLEETD_TEST_DATA.
SHARED_DATA = Path(os.environ.get("FLEETD_TEST_DATA") or ROOT.parent / "shared" / "data")

# Below Linux's ephemeral range (32768-60999): a port handed out here must not be taken by some
# process's outgoing connection before the test's server binds it.
_PORT_LO, _PORT_HI = 20000, 32768
_port_lock = threading.Lock()
_next_port = [_PORT_LO + (int(time.time() * 1000) % (_PORT_HI - _PORT_LO))]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now, outside the ephemeral range."""
    with _port_lock:
        while True:
            port = _next_port[0]
            _next_port[0] = _PORT_LO + (port - _PORT_LO + 1) % (_PORT_HI - _PORT_LO)
            with socket.socket() as s:
                try:
                    s.bind(("127.0.0.1", port))
                except OSError:
                    continue
                return port


def free_port_range(n: int) -> int:
    """The first of ``n`` consecutive free ports on 127.0.0.1."""
    while True:
        first = free_port()
        ports = [first]
        for _ in range(n - 1):
            p = free_port()
            if p != ports[-1] + 1:
                break
            ports.append(p)
        if len(ports) == n:
            return first


@pytest.fixture(autouse=True)
def _own_home(tmp_path_factory, monkeypatch):
    """Every test gets a home of its own: nothing a test starts (a station's data_dir defaults
    to ~/.local/state/fleetd) writes to the real one."""
    monkeypatch.setenv("HOME", str(tmp_path_factory.mktemp("home")))


def api_client(rt, role: str = "operator", **kwargs):
    """A TestClient of ``rt``'s API as a user with ``role`` (made in the station's data_dir), on
    a loopback Host, saying ``Content-Type: application/json`` (every POST must, bodiless ones
    too); ``kwargs`` go to the TestClient."""
    from fastapi.testclient import TestClient

    from fleetd.api.app import create_app
    from fleetd.security.api_users import UserStore

    token = UserStore(rt.cfg.data_path()).add(f"test-{role}", role)
    headers = {"Authorization": f"Bearer {token}", "Content-Type": "application/json", **kwargs.pop("headers", {})}
    return TestClient(create_app(rt), base_url="http://127.0.0.1", headers=headers, **kwargs)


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


class BusMesh:
    """Buses and bus configs on loopback that all connect to each other (peer mode, no scouting)."""

    def __init__(self) -> None:
        self.buses = []
        self.endpoints: list[str] = []

    def config(self, fleet: str = "test"):
        """A config for a session made elsewhere (e.g. by a runtime under test), joined to the mesh."""
        from agents.config.bus import BusConfig

        ep = f"tcp/127.0.0.1:{free_port()}"
        cfg = BusConfig(fleet=fleet, listen=(ep,), connect=tuple(self.endpoints))
        self.endpoints.append(ep)
        return cfg

    def __call__(self, fleet: str = "test"):
        from agents.transport.bus import Bus

        bus = Bus(self.config(fleet))
        self.buses.append(bus)
        return bus

    def close(self) -> None:
        for bus in reversed(self.buses):
            bus.close()


@pytest.fixture
def bus_mesh():
    mesh = BusMesh()
    yield mesh
    mesh.close()


@pytest.fixture
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.skip(f"test data folder {SHARED_DATA} is absent (../shared/data beside the checkout, or set "
                    f"FLEETD_TEST_DATA; the README's Tests section says what it holds and where it comes from)")
    return SHARED_DATA


def raster_polygons(polygons, res_m: float = 0.05, bounds=(-15.0, -20.0, 55.0, 30.0)):
    """Boolean raster of polygons (world metres) over ``bounds``: for IoU between obstacle outlines."""
    import cv2
    import numpy as np

    x0, y0, x1, y1 = bounds
    img = np.zeros((int((y1 - y0) / res_m), int((x1 - x0) / res_m)), np.uint8)
    for p in polygons:
        px = np.round(((np.asarray(p, float) - (x0, y0)) / res_m - 0.5) * 16).astype(np.int32)
        cv2.fillPoly(img, [px], 1, shift=4)
    return img.astype(bool)
