"""One harness per registered driver, for the conformance suite (`test_conformance.py`).

Each puts its driver in front of the same simulated world, through the device's real
protocol: the ``sim`` driver over real Zenoh; ``mavlink`` over real MAVLink 2 (UDP) to the
simulator's ArduPilot Rover; ``parts`` over ptys to the simulator's RoboClaw and RPLIDAR and
through a real gpsd reading its NMEA.  A harness says how to break and mend its device.
"""
from __future__ import annotations

import threading
import time

import numpy as np

from agents.config import AgentConfig
from agents.drivers.driver import DriverContext, driver_factory
from agents.wire.messages import VelocityCommand
from sim_backends.config.scenario import HardwareSpec, load_scenario
from sim_backends.runtime.server import SimServer
from sim_backends.world import SimWorld
from tests.conftest import free_port, wait_for


class WorldClock:
    """The fleet clock a driver stamps with: the simulated world's time."""

    def __init__(self, harness):
        self.h = harness

    def now(self) -> float:
        return self.h.now()

    def wait_until(self, t, stop):
        while not stop.is_set() and self.now() < t:
            stop.wait(0.005)
        return not stop.is_set()


def scenario_with(hardware: HardwareSpec | None = None):
    sc = load_scenario("default")
    if hardware is None:
        return sc
    robots = [r.model_copy(update={"hardware": hardware}) if r.id == "r1" else r for r in sc.robots]
    return sc.model_copy(update={"robots": robots})


class Harness:
    """Base: a driver for r1 in front of a world; ``truth_v`` is the robot's true speed."""

    name = ""
    can_fault = True
    odometry_hz = 50.0
    has_scan = True
    has_gps = True

    def now(self) -> float:
        return self.world.t

    def advance(self, seconds: float) -> None:
        end = self.now() + seconds
        wait_for(lambda: self.now() >= end, 20 + 3 * seconds, f"{seconds} simulated seconds")

    def engaged(self) -> bool:
        """Whether the device takes commands yet (a flight controller must be in GUIDED and armed)."""
        return True

    def pause(self, wall_s: float) -> None:
        """Let ``wall_s`` of the harness's time pass (a world stepped by hand steps that long)."""
        time.sleep(wall_s)

    def truth_v(self) -> float:
        return self.world.robots["r1"].state.v

    def truth_x(self) -> float:
        return self.world.robots["r1"].state.x

    def vel(self, v: float, omega: float = 0.0, ttl: float = 0.5) -> VelocityCommand:
        t = self.now()
        return VelocityCommand(stamp_s=t, deadline_s=t + ttl, robot_id="r1", v_mps=v, omega_radps=omega)

    def break_device(self) -> None:
        raise NotImplementedError

    def mend_device(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        pass


class InProcessHarness(Harness):
    name = "in_process"
    can_fault = False     # bound to the world itself: there is no device to lose

    def __init__(self, _tmp_path, _bus_mesh):
        from sim_backends.adapters.inprocess_driver import InProcessDriver

        self.world = SimWorld(scenario_with(), np.random.default_rng(0))
        self.driver = InProcessDriver(self.world, "r1")

    def pause(self, wall_s):
        self.advance(wall_s)

    def advance(self, seconds):
        end = self.world.t + seconds
        while self.world.t < end - 1e-9:
            for rid, sensor, msg in self.world.step(0.01).sensors:
                if rid == "r1":
                    self.driver.deliver(sensor, msg)


class ServerHarness(Harness):
    """A `SimServer` on a thread (real Zenoh), optionally presenting r1 as hardware."""

    speed = 1.0

    def _serve(self, scenario, bus_mesh, **kw):
        self.scenario = scenario
        self.server = SimServer(scenario, bus_mesh.config(), speed_factor=self.speed, **kw)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        wait_for(lambda: self.server.world.t > 0.1, 20, "the simulator running")

    @property
    def world(self):
        return self.server.world

    def close(self):
        self.server.close()
        self.thread.join(5)


class SimBusHarness(ServerHarness):
    name = "sim"
    speed = 5.0

    def __init__(self, _tmp_path, bus_mesh):
        from agents.drivers.sim_bus import SimBusDriver

        self.mesh = bus_mesh
        self._serve(scenario_with(), bus_mesh)
        self.driver = SimBusDriver(bus_mesh(), "r1", silent_s=2.0)
        self._gone_at = None

    def now(self):
        return self.server.world.t + (self._gone_at or 0.0)

    def break_device(self):          # the simulator process gone
        self._gone_at = self.server.world.t
        self.server.close()
        self.thread.join(5)

    def mend_device(self):           # and started again
        self._serve(scenario_with(), self.mesh)
        self._gone_at = None


class MavlinkHarness(ServerHarness):
    name = "mavlink"
    has_scan = False       # a Rover's lidar is not the flight controller's

    def __init__(self, _tmp_path, bus_mesh):
        from sim_backends.config.process_configs import rover_system_id

        port = free_port()
        sc = scenario_with(HardwareSpec(kind="mavlink_rover", gps_fix_s=0.3, origin_s=0.6))
        self._serve(sc, bus_mesh, rover_urls={"r1": f"udpin:127.0.0.1:{port}"})
        self.odometry_hz = 25.0
        o = sc.world.origin
        cfg = AgentConfig(robot_id="r1", origin={"lat_deg": o.lat_deg, "lon_deg": o.lon_deg, "alt_m": o.alt_m},
                          driver={"name": "mavlink", "mavlink": {"url": f"udpout:127.0.0.1:{port}",
                                                                 "target_system": rover_system_id(sc, "r1"),
                                                                 "ready_timeout_s": 30}})
        self.driver = driver_factory("mavlink")(DriverContext(cfg, None, WorldClock(self)))
        self.rover = self.server.hardware["r1"]

    def engaged(self):
        return self.driver.link.engaged

    def break_device(self):          # the pilot flips the mode switch: someone else has the vehicle
        from sim_backends.world.rover_autopilot import RoverMode

        with self.server._lock:
            self.rover.ap.pilot_mode(RoverMode.MANUAL)

    def mend_device(self):           # the pilot lets go (sticks centred); the operator asks it back
        with self.server._lock:
            self.rover.ap.rc_input(0.0, 0.0)


class PartsHarness(ServerHarness):
    name = "parts"
    odometry_hz = 25.0       # the RoboClaw polled at the agent's rate

    def __init__(self, tmp_path, bus_mesh):
        from sim_backends.devices.gnss import gpsd_binary, start_gpsd
        from sim_backends.config.process_configs import device_paths

        if gpsd_binary() is None:
            raise RuntimeError("gpsd is not installed (apt-get install gpsd): the parts driver reads it")
        hw = HardwareSpec(kind="parts")
        sc = scenario_with(hw)
        dev = tmp_path / "dev"
        self._serve(sc, bus_mesh, hardware_dir=str(dev))
        paths = device_paths(dev, "r1")
        gpsd_port = free_port()
        self.gpsd = start_gpsd(paths["gps"], gpsd_port, tmp_path / "gpsd.sock", tmp_path / "gpsd.log")
        o = sc.world.origin
        cfg = AgentConfig(robot_id="r1", origin={"lat_deg": o.lat_deg, "lon_deg": o.lon_deg, "alt_m": o.alt_m},
                          driver={"name": "parts", "parts": {
                              "motor": {"port": str(paths["roboclaw"]), "counts_per_rev": hw.counts_per_rev,
                                        "wheel_diameter_m": hw.wheel_diameter_m, "track_m": hw.track_m},
                              "gps": {"port": gpsd_port},
                              "lidar": {"port": str(paths["rplidar"]), "motor": "pwm",
                                        "mount": {"yaw_rad": hw.lidar_mount_yaw_rad}}}})
        self.driver = driver_factory("parts")(DriverContext(cfg, None, WorldClock(self)))
        self.binding = self.server.hardware["r1"]

    def break_device(self):          # the motor controller's USB cable pulled
        self.binding.roboclaw.port.unplug()

    def mend_device(self):           # and plugged in again
        self.binding.roboclaw.port.replug()

    def close(self):
        super().close()
        self.gpsd.terminate()
        self.gpsd.wait(5)


HARNESSES = {h.name: h for h in (InProcessHarness, SimBusHarness, MavlinkHarness, PartsHarness)}
