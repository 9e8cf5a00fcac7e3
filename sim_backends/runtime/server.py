"""The simulator process of the distributed runtime (``fleet-sim serve``).

It steps a `SimWorld` in real time times the scenario's speed factor and exposes each
robot on the bus as a driver sees hardware: sensor messages out (``sim/robot/<id>/sensors``:
each clock period's odometry and GPS readings in one `SensorBatch`, sent just before the clock;
``sim/robot/<id>/scan``: each scan), velocity commands in (``sim/robot/<id>/cmd_vel``).
A robot of the scenario with ``hardware`` is presented instead as that hardware
(`sim_backends.runtime.hardware`): an ArduPilot Rover on a MAVLink URL, or a board's devices
on ptys; robots named in ``without`` are left out of the world (real robots elsewhere).
It also publishes the simulated clock (25 Hz of simulated time), ground truth (25 Hz) and
collision events, and announces itself by a liveliness token.
"""
from __future__ import annotations

import logging
import secrets
import threading
import time

import numpy as np

from agents.config.bus import BusConfig

from agents.transport.bus import Bus
from agents.wire.keys import FleetKeys
from agents.wire.messages import SensorBatch, SimClock, VelocityCommand
from sim_backends.config.scenario import Scenario
from sim_backends.world import SimWorld

log = logging.getLogger(__name__)

TRUTH_HZ = 25.0
# The clock goes out at this rate of simulated time; receivers extrapolate up to one period.
CLOCK_HZ = 25.0


class SimServer:
    def __init__(self, scenario: Scenario, bus_cfg: BusConfig, speed_factor: float | None = None, seed: int | None = None,
                 drone_mavlink: str | None = None, drone_signing_key: bytes | None = None,
                 hardware_dir: str | None = None, rover_urls: dict[str, str] | None = None,
                 without: tuple[str, ...] = (), rover_signing_key: bytes | None = None):
        unknown = set(without) - {r.id for r in scenario.robots}
        if unknown:
            raise ValueError(f"--without {', '.join(sorted(unknown))}: not robots of the scenario")
        if without:     # real robots elsewhere: the simulated world leaves them out
            scenario = scenario.model_copy(update={"robots": [r for r in scenario.robots if r.id not in without]})
        self.scenario = scenario
        self.speed = speed_factor or scenario.clock.speed_factor
        self.world = SimWorld(scenario, np.random.default_rng(scenario.scenario.seed if seed is None else seed))
        self.bus = Bus(bus_cfg)
        # this run's epoch: a restarted simulator's clock starts again, and the others know it is not stale
        self.epoch = secrets.randbits(62)
        self.keys = FleetKeys(bus_cfg.fleet)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._finished = threading.Event()
        self._finished.set()   # not running
        self.behind_s = 0.0
        from sim_backends.runtime.hardware import bindings_for

        # robots presented as hardware (a Rover flight controller, a board's devices on ptys)
        self.hardware = bindings_for(scenario, hardware_dir, rover_urls or {}, rover_signing_key)
        self.bus.subscribe(f"{self.keys.root}/sim/robot/*/cmd_vel", VelocityCommand, self._on_cmd_vel)
        self.drone = None
        if scenario.drone is not None and drone_mavlink:
            from sim_backends.runtime.simulated_drone import SimulatedDrone

            self.drone = SimulatedDrone(scenario, drone_mavlink, np.random.default_rng(self.world.rng.integers(1 << 31)),
                                        drone_signing_key)

    def _on_cmd_vel(self, key: str, cmd: VelocityCommand) -> None:
        if self.keys.robot_id_from(key) != cmd.robot_id:
            self.bus.drops.count(key, "wrong_robot", f"robot_id {cmd.robot_id!r} does not match its key")
            return
        if cmd.robot_id in self.hardware:
            self.bus.drops.count(key, "hardware", f"{cmd.robot_id} is driven through its hardware, not the bus")
            return
        with self._lock:
            self.world.set_velocity(cmd)

    def run(self) -> None:
        self._finished.clear()
        try:
            self._run()
        finally:
            self._finished.set()

    def _run(self) -> None:
        self.bus.declare_presence(self.keys.alive_sim)
        dt = 1.0 / self.scenario.clock.physics_hz
        truth_every = max(1, round(self.scenario.clock.physics_hz / TRUTH_HZ))
        clock_every = max(1, round(self.scenario.clock.physics_hz / CLOCK_HZ))
        clock_period = clock_every * dt
        wall0 = time.perf_counter()
        tick = 0
        pending = {rid: {"odom": [], "gps": []} for rid in self.world.robots if rid not in self.hardware}
        log.info("simulating '%s' at %.1fx real time", self.scenario.scenario.name, self.speed)
        while not self._stop.is_set():
            tick += 1
            with self._lock:
                for binding in self.hardware.values():
                    binding.step(self.world.t, self.world)
                out = self.world.step(dt)
                t = self.world.t
            for rid, sensor, msg in out.sensors:
                binding = self.hardware.get(rid)
                if binding is not None:
                    binding.on_sensor(sensor, msg)
                elif sensor == "scan":
                    self.bus.publish(self.keys.sim_sensor(rid, "scan"), msg, reliable=False)
                else:
                    pending[rid][sensor].append(msg)
            for ev in out.collisions:
                log.warning("collision at t=%.2f s: %s with %s (%s)", ev.stamp_s, ev.a, ev.b, ev.what)
                self.bus.publish(self.keys.sim_collision, ev)
            if tick % clock_every == 0:
                # each robot's readings of the period in one message, ahead of the clock that ends it
                for rid, readings in pending.items():
                    if readings["odom"] or readings["gps"]:
                        self.bus.publish(self.keys.sim_sensor(rid, "sensors"),
                                         SensorBatch(stamp_s=t, robot_id=rid, odometry=tuple(readings["odom"]),
                                                     gps=tuple(readings["gps"])))
                        readings["odom"].clear()
                        readings["gps"].clear()
                self.bus.publish(self.keys.sim_clock, SimClock(stamp_s=t, speed_factor=self.speed, period_s=clock_period,
                                                               epoch=self.epoch))
            if self.drone is not None:
                frame = self.drone.step(t, dt, self.world)
                if frame is not None:
                    self.bus.put_bytes(self.keys.drone_frame(self.drone.id), frame, reliable=False)
            if tick % truth_every == 0:
                with self._lock:
                    truth = self.world.truth()
                self.bus.publish(self.keys.sim_truth, truth, reliable=False)
            lag = (time.perf_counter() - wall0) - t / self.speed
            self.behind_s = max(0.0, lag)
            if lag < 0:
                self._stop.wait(-lag)

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self.stop()
        self._finished.wait(5.0)   # the loop may be mid-publish: let it end before the session goes
        if self.drone is not None:
            self.drone.close()
        for binding in self.hardware.values():
            binding.close()
        self.bus.close()
