"""One conformance suite for every `RobotDriver`: the bus driver against the simulator process's
server (real Zenoh) and the in-process driver bound to the world."""
import threading

import numpy as np
import pytest

from agents.drivers.sim_bus import SimBusDriver
from agents.wire.keys import FleetKeys
from agents.wire.messages import SimClock, VelocityCommand
from sim_backends.adapters.inprocess_driver import InProcessDriver
from sim_backends.config.scenario import load_scenario
from sim_backends.runtime.server import SimServer
from sim_backends.world import SimWorld
from tests.conftest import wait_for


class InProcessHarness:
    def __init__(self, scenario):
        self.world = SimWorld(scenario, np.random.default_rng(0))
        self.driver = InProcessDriver(self.world, "r1")

    def now(self):
        return self.world.t

    def advance(self, seconds):
        end = self.world.t + seconds
        while self.world.t < end - 1e-9:
            for rid, sensor, msg in self.world.step(0.01).sensors:
                if rid == "r1":
                    self.driver.deliver(sensor, msg)

    def close(self):
        pass


class BusHarness:
    def __init__(self, scenario, bus_mesh):
        self.server = SimServer(scenario, bus_mesh.config(), speed_factor=5.0)
        self.bus = bus_mesh()
        self.driver = SimBusDriver(self.bus, "r1")
        self.t = 0.0
        self.bus.subscribe(FleetKeys("test").sim_clock, SimClock, lambda _k, m: setattr(self, "t", m.stamp_s))
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        wait_for(lambda: self.t > 0.1, 20, "the simulator's clock on the bus")

    def now(self):
        return self.t

    def advance(self, seconds):
        end = self.t + seconds
        wait_for(lambda: self.t >= end, 10 + seconds, f"{seconds} simulated seconds")

    def close(self):
        self.server.close()
        self.thread.join(5)


@pytest.fixture(params=["in_process", "bus"])
def harness(request, bus_mesh):
    scenario = load_scenario("default")
    h = InProcessHarness(scenario) if request.param == "in_process" else BusHarness(scenario, bus_mesh)
    yield h
    h.close()


def vel(h, v, ttl=0.5):
    t = h.now()
    return VelocityCommand(stamp_s=t, deadline_s=t + ttl, robot_id="r1", v_mps=v, omega_radps=0.0)


def test_sensors_arrive_in_order_at_their_rates(harness):
    harness.driver.read()
    harness.advance(1.0)
    r = harness.driver.read()
    stamps = [m.stamp_s for m in r.odometry]
    assert stamps == sorted(stamps)
    assert 40 <= len(r.odometry) <= 60          # 50 Hz
    assert 3 <= len(r.gps) <= 7                 # 5 Hz
    assert r.scan is not None and len(r.scan.ranges_m) == 360


def test_velocity_moves_the_robot_and_expiry_stops_it(harness):
    harness.driver.read()
    for _ in range(10):
        harness.driver.set_velocity(vel(harness, 0.5))
        harness.advance(0.2)
    r = harness.driver.read()
    assert r.odometry[-1].x_m > 0.5 and r.odometry[-1].v_mps > 0.3
    harness.advance(2.0)                        # no further command: the last one expired
    r = harness.driver.read()
    assert r.odometry[-1].v_mps == 0.0
