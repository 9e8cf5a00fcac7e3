"""One conformance suite for every `RobotDriver` (docs/hardware.md): each registered driver, in
front of the simulated world through its device's real protocol (`harnesses`), must

* answer ``read`` at once before any data came, and deliver its sensors in time order;
* move the robot on a velocity command and let it stop when the command expires;
* stop the robot when it is closed;
* report a broken device as a fault, and the robot stop;
* after the device is back, keep the fault (latched) until ``reclaim``, then drive again.
"""
import time

import pytest

from agents.drivers.driver import DRIVERS, driver_factory
from tests.conftest import wait_for
from tests.integration.drivers.harnesses import HARNESSES


def make(request, tmp_path, bus_mesh):
    cls = HARNESSES[request.param]
    if cls.name == "parts":
        from sim_backends.devices.gnss import gpsd_binary

        if gpsd_binary() is None:
            pytest.skip("gpsd is not installed (Debian: apt-get install gpsd gpsd-clients; .ci/run installs it)")
    h = cls(tmp_path, bus_mesh)
    request.addfinalizer(lambda: (h.driver.close(), h.close()))
    return h


@pytest.fixture(params=sorted(HARNESSES))
def harness(request, tmp_path, bus_mesh):
    return make(request, tmp_path, bus_mesh)


@pytest.fixture(params=sorted(n for n, h in HARNESSES.items() if h.can_fault))
def faulty(request, tmp_path, bus_mesh):
    return make(request, tmp_path, bus_mesh)


def test_every_registered_driver_has_a_harness():
    driver_factory("sim")     # registers the built-in drivers
    assert set(DRIVERS) <= set(HARNESSES), f"drivers without a conformance harness: {set(DRIVERS) - set(HARNESSES)}"


def engage(h, timeout_s=30.0):
    """Send a standing-still command until the driver delivers odometry and reports no fault."""
    def ready():
        h.driver.set_velocity(h.vel(0.0))
        h.pause(0.05)
        r = h.driver.read()
        return r.odometry and not r.fault and h.engaged()
    wait_for(ready, timeout_s, f"{h.name}: odometry, no fault, taking commands", poll_s=0.05)


def drive(h, v, seconds, omega=0.0):
    """Command (v, omega) every 0.04 s for ``seconds`` of simulated time."""
    end = h.now() + seconds
    while h.now() < end:
        h.driver.set_velocity(h.vel(v, omega))
        h.pause(0.04)


def test_read_before_data_arrives_returns_at_once(harness):
    t = time.monotonic()
    r = harness.driver.read()
    assert time.monotonic() - t < 0.5
    assert isinstance(r.odometry, list) and isinstance(r.gps, list)


def test_sensors_arrive_in_time_order(harness):
    engage(harness)
    harness.driver.read()
    harness.advance(2.0)
    r = harness.driver.read()
    stamps = [m.stamp_s for m in r.odometry]
    assert stamps == sorted(stamps)
    assert len(r.odometry) >= 0.5 * harness.odometry_hz * 2.0, f"{len(r.odometry)} odometry readings in 2 s"
    assert all(m.robot_id == "r1" for m in r.odometry + r.gps)
    if harness.has_gps:
        assert r.gps, "GPS fixes"
        assert [g.stamp_s for g in r.gps] == sorted(g.stamp_s for g in r.gps)
    if harness.has_scan and r.scan is None:
        wait_for(lambda: (harness.pause(0.1), harness.driver.read().scan)[1] is not None, 10, "a scan")


def test_velocity_moves_the_robot_and_expiry_stops_it(harness):
    engage(harness)
    x0 = harness.truth_x()
    drive(harness, 0.5, 2.0)
    assert harness.truth_x() - x0 > 0.4, "the robot drove forward (world +x, its heading)"
    r = harness.driver.read()
    assert r.odometry and r.odometry[-1].v_mps > 0.2
    # no further command: the last one expires and the robot stops
    wait_for(lambda: (harness.advance(0.2), abs(harness.truth_v()) < 0.01)[1], 30, "the robot to stop")


def test_close_stops_the_robot(harness):
    engage(harness)
    drive(harness, 0.5, 1.5)
    harness.driver.set_velocity(harness.vel(0.5, ttl=1.5))
    harness.driver.close()
    wait_for(lambda: (harness.advance(0.2), abs(harness.truth_v()) < 0.01)[1], 30, "the robot to stop after close")


def test_a_broken_device_is_a_fault_and_the_robot_stops(faulty):
    engage(faulty)
    drive(faulty, 0.5, 1.0)
    faulty.break_device()

    def fault():
        faulty.driver.set_velocity(faulty.vel(0.5))
        return faulty.driver.read().fault
    text = wait_for(fault, 30, f"{faulty.name}: a fault")
    assert isinstance(text, str) and text
    if faulty.name != "sim":          # a simulator that is gone moves nothing
        wait_for(lambda: (faulty.driver.set_velocity(faulty.vel(0.5)), abs(faulty.truth_v()) < 0.01)[1], 30,
                 "the robot to stop")


def test_a_mended_device_waits_for_the_rejoin(faulty):
    engage(faulty)
    faulty.break_device()
    wait_for(lambda: faulty.driver.read().fault, 30, "a fault")
    faulty.mend_device()
    wait_for(lambda: "rejoin" in (faulty.driver.read().fault or ""), 30,
             f"{faulty.name}: the device back, the fault latched for the rejoin")
    x0 = faulty.truth_x()
    drive(faulty, 0.5, 1.0)
    assert abs(faulty.truth_x() - x0) < 0.05, "the robot does not move before the rejoin"
    faulty.driver.reclaim()
    engage(faulty)
    x0 = faulty.truth_x()
    drive(faulty, 0.5, 2.0)
    assert faulty.truth_x() - x0 > 0.3, "after the rejoin it drives again"
