"""The agent under systemd's notification protocol, with a real Unix datagram socket as the
service manager's: READY once running, WATCHDOG=1 from the control loop, and none once the loop
hangs (so systemd would restart it after WatchdogSec)."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time

import pytest

from agents.config import AgentConfig
from agents.runtime.agent_runtime import AgentRuntime
from agents.runtime.service_notify import ServiceNotifier
from tests.conftest import wait_for


@pytest.fixture
def manager(tmp_path):
    """The service manager's end: a datagram socket; returns (its path, the messages so far)."""
    path = str(tmp_path / "notify")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(path)
    got: list[str] = []
    stop = threading.Event()

    def read():
        sock.settimeout(0.2)
        while not stop.is_set():
            try:
                got.append(sock.recv(4096).decode())
            except socket.timeout:
                pass

    t = threading.Thread(target=read, daemon=True)
    t.start()
    yield path, got
    stop.set()
    t.join()
    sock.close()


def test_outside_systemd_the_notifier_does_nothing():
    n = ServiceNotifier({})
    assert not n.enabled and n.watchdog_period_s is None
    n.ready("x")
    n.pet()


def test_the_watchdog_is_petted_at_most_twice_a_period(manager):
    path, got = manager
    n = ServiceNotifier({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "200000000"})     # 200 s
    assert n.watchdog_period_s == 100.0
    for _ in range(5):
        n.pet()
    n.ready("up")
    wait_for(lambda: len(got) >= 2, 10, "two datagrams")
    assert got[0] == "WATCHDOG=1" and got[1].startswith("READY=1\nSTATUS=up")
    time.sleep(0.3)
    assert len(got) == 2


def test_a_watchdog_meant_for_another_process_is_not_petted(manager):
    path, _ = manager
    assert ServiceNotifier({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "1000000", "WATCHDOG_PID": "1"}).watchdog_period_s is None


class _HangingDriver:
    """A driver whose read blocks once ``hang`` is set (a device read that never returns)."""

    def __init__(self):
        self.hang = threading.Event()
        self.release = threading.Event()
        from agents.agent.readings import SensorReadings

        self.readings = SensorReadings

    def read(self):
        if self.hang.is_set():
            self.release.wait()
        return self.readings()

    def set_velocity(self, cmd):
        pass

    def reclaim(self):
        pass

    def close(self):
        self.release.set()


def test_the_agent_pets_from_its_loop_and_stops_when_the_loop_hangs(manager, bus_mesh):
    path, got = manager
    notifier = ServiceNotifier({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "100000"})     # pet every 50 ms at most
    driver = _HangingDriver()
    cfg = AgentConfig(robot_id="r1", clock="wall")
    rt = AgentRuntime(cfg, bus=bus_mesh(), driver=driver, notifier=notifier)
    rt.start()
    try:
        wait_for(lambda: any(m.startswith("READY=1") for m in got), 20, "READY")
        wait_for(lambda: got.count("WATCHDOG=1") >= 3, 20, "the loop's pets")
        driver.hang.set()
        time.sleep(0.5)                                   # the tick under way ends, the next one hangs
        pets = got.count("WATCHDOG=1")
        time.sleep(1.0)
        assert got.count("WATCHDOG=1") == pets            # a hung loop pets no more
    finally:
        driver.release.set()
        rt.close()


def test_the_agent_process_tells_systemd_it_is_ready(manager, tmp_path):
    """`fleet-agent` itself, as the unit starts it: READY and pets reach the socket in NOTIFY_SOCKET."""
    path, got = manager
    from tests.conftest import free_port

    cfg = tmp_path / "agent.toml"
    cfg.write_text(f'clock = "wall"\n[bus]\nlisten = ["tcp/127.0.0.1:{free_port()}"]\n')
    env = {**os.environ, "NOTIFY_SOCKET": path, "WATCHDOG_USEC": "2000000"}
    proc = subprocess.Popen([sys.executable, "-m", "agents.cli.main", "--robot-id", "r1", "--config", str(cfg)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: any(m.startswith("READY=1") for m in got), 60, "READY from fleet-agent")
        wait_for(lambda: "WATCHDOG=1" in got, 30, "a pet from its loop")
    finally:
        proc.terminate()
        proc.wait(10)
    wait_for(lambda: "STOPPING=1" in got, 10, "STOPPING")


def test_fleetd_is_ready_once_its_api_listens_and_pets_from_its_loop(manager, tmp_path):
    from tests.conftest import free_port

    path, got = manager
    port = free_port()
    cfg = tmp_path / "station.toml"
    cfg.write_text(f'data_dir = "{tmp_path / "data"}"\n[api]\nport = {port}\n[api.auth]\nenabled = false\n'
                   f'[bus]\nlisten = ["tcp/127.0.0.1:{free_port()}"]\n')
    env = {**os.environ, "NOTIFY_SOCKET": path, "WATCHDOG_USEC": "2000000"}
    proc = subprocess.Popen([sys.executable, "-m", "fleetd.cli.main", "--config", str(cfg)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: any(m.startswith("READY=1") for m in got), 90, "READY from fleetd")
        ready = next(m for m in got if m.startswith("READY=1"))
        assert f"API on 127.0.0.1:{port}" in ready
        import urllib.request

        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/fleet", timeout=10) as r:   # it does listen
            assert r.status == 200
        wait_for(lambda: "WATCHDOG=1" in got, 30, "a pet from the station's loop")
    finally:
        proc.terminate()
        proc.wait(20)
