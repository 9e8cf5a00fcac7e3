"""The RPLIDAR driver against the emulated A2 on a pty: the start-up sequence, nodes turned into
the wire's scan with the mounting pose, resynchronising after noise, and the failure modes
(an unhealthy lidar, the cable pulled)."""
import math
import threading

import numpy as np
import pytest

from agents.config.drivers import MountPose, RplidarConfig
from agents.drivers.rplidar import decode_node, request, scan_from_samples, RplidarScanner
from agents.runtime.clock import WallClock
from sim_backends.devices.pty_port import PtyPort
from sim_backends.devices.rplidar import RplidarEmulator, node
from tests.conftest import wait_for

INC = 2 * math.pi / 360


class Spinner:
    """The world's side: a revolution every 0.1 s with a wall 2 m ahead of the robot (base frame)."""

    def __init__(self, emu):
        self.emu = emu
        self.ranges = np.full(360, np.inf)
        self.ranges[175:186] = 2.0            # beam 180 points at 0 rad: straight ahead
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        while not self._stop.wait(0.1):
            self.emu.on_scan(-math.pi, INC, self.ranges)

    def stop(self):
        self._stop.set()
        self.thread.join(2)


@pytest.fixture
def rig(tmp_path):
    emu = RplidarEmulator(PtyPort(tmp_path / "rplidar"), mount_yaw_rad=math.pi).start()
    spin = Spinner(emu)
    lidar = RplidarScanner(RplidarConfig(port=str(tmp_path / "rplidar"), motor="pwm", mount={"yaw_rad": math.pi}),
                           WallClock(), "r3")
    lidar.retry_s = 0.2
    lidar.start()
    yield emu, lidar
    lidar.stop()
    spin.stop()
    emu.close()


def test_nodes_and_requests_are_the_documented_bytes():
    assert request(0x20) == b"\xa5\x20"
    assert request(0xF0, b"\x94\x02") == b"\xa5\xf0\x02\x94\x02" + bytes([0xA5 ^ 0xF0 ^ 0x02 ^ 0x94 ^ 0x02])
    raw = node(True, 47, 90.0, 1.5)
    assert decode_node(raw) == (True, 47, 90.0, 1.5)
    assert decode_node(bytes([raw[0] | 0b11]) + raw[1:]) is None        # S and !S both set: out of step
    assert decode_node(raw[:1] + bytes([raw[1] & 0xFE]) + raw[2:]) is None   # check bit clear


def test_the_mount_turns_and_shifts_the_returns_into_the_base_frame():
    mount = MountPose(x_m=0.2, y_m=0.0, yaw_rad=math.pi)
    # a return 1 m "ahead" of a lidar facing backwards, 0.2 m in front of the base: 0.8 m behind the base
    out = scan_from_samples(np.array([0.0]), np.array([1.0]), mount, 360, 0.15, 12.0)
    k = int(np.argmin(out))
    assert out[k] == pytest.approx(0.8) and (-math.pi + k * INC) == pytest.approx(-math.pi)
    # 90 degrees clockwise on the device is to the robot's left when it faces backwards
    out = scan_from_samples(np.array([90.0]), np.array([1.0]), MountPose(yaw_rad=math.pi), 360, 0.15, 12.0)
    assert -math.pi + int(np.argmin(out)) * INC == pytest.approx(math.pi / 2)
    assert np.isinf(scan_from_samples(np.array([0.0]), np.array([0.05]), MountPose(), 360, 0.15, 12.0)).all()


def test_scans_arrive_with_the_wall_ahead(rig):
    emu, lidar = rig
    scan = wait_for(lidar.latest, 10, "a scan")
    r = np.asarray(scan.ranges_m)
    hits = np.flatnonzero(np.isfinite(r))
    assert set(hits) == set(range(175, 186)), "the wall where it is, in the base frame, counter-clockwise"
    assert np.allclose(r[hits], 2.0, atol=0.002)
    assert "model 0x28" in lidar.info and emu.pwm == 660


def test_noise_on_the_line_is_skipped(rig):
    emu, lidar = rig
    wait_for(lidar.latest, 10, "a scan")
    emu.port.write(b"\x01\x02\x03")           # three stray bytes in the stream
    wait_for(lambda: lidar.bad_nodes > 0, 5, "the driver to notice")
    n = lidar.scans
    wait_for(lambda: lidar.scans > n + 3, 10, "scans again after the noise")
    assert lidar.fault.text is None


def test_an_unhealthy_lidar_is_a_fault_even_after_a_reset(rig):
    emu, lidar = rig
    wait_for(lidar.latest, 10, "a scan")
    emu.set_health(2, 0x8001)
    def unhealthy():
        text = lidar.fault.text or ""
        return "protection stop" in text and text
    text = wait_for(unhealthy, 20, "the lidar's protection stop reported")
    assert "0x8001" in text
    emu.set_health(0)
    wait_for(lambda: "rejoin" in (lidar.fault.text or ""), 20, "scanning again, the fault latched")


def test_the_cable_pulled_is_a_fault(rig):
    emu, lidar = rig
    wait_for(lidar.latest, 10, "a scan")
    emu.port.unplug()
    assert wait_for(lambda: lidar.fault.text, 10, "a fault")
    emu.port.replug()
    wait_for(lambda: "rejoin" in (lidar.fault.text or "") and lidar.latest(), 20, "scans again, the fault latched")
