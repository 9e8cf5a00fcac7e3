"""The agent process: wires an `Agent` to the bus, its driver and a clock.

Station commands and heartbeats are queued by Zenoh and drained at each tick (no Python
work per message between ticks); group commands (e-stop) are handled the moment they
arrive.  The loop thread ticks at ``loop_hz`` on the fleet clock, reads the driver, steps
the agent, commands the driver and publishes the state (and, for a lidar robot, the scan).
"""
from __future__ import annotations

import logging
import platform
import threading
import time

from agents.agent import Agent
from agents.transport.bus import Bus
from agents.runtime.build_info import installed_version
from agents.runtime.clock import BusClock, Clock, WallClock, run_periodic
from agents.runtime.service_notify import ServiceNotifier
from agents.config import AgentConfig
from agents.drivers.driver import DriverContext, RobotDriver, driver_factory
from agents.wire.agent_info import AgentInfo
from agents.wire.keys import FleetKeys
from agents.wire.messages import (
    CameraFix,
    GroupCommand,
    RejoinRequest,
    RobotState,
    SimClock,
    SlamFix,
    SlotCommand,
    StationHeartbeat,
    VelocityCommand,
)

log = logging.getLogger(__name__)

INFO_PERIOD_S = 5.0     # how often the agent repeats its build (`AgentInfo`), wall seconds


class AgentRuntime:
    def __init__(self, cfg: AgentConfig, bus: Bus | None = None, driver: RobotDriver | None = None,
                 notifier: ServiceNotifier | None = None):
        self.cfg = cfg
        # systemd's READY and watchdog (a no-op outside a Type=notify unit)
        self.notifier = notifier or ServiceNotifier()
        self._info_sent = float("-inf")
        self.bus = bus or Bus(cfg.bus)
        self.keys = FleetKeys(cfg.bus.fleet)
        self.agent = Agent(cfg)
        self.clock: Clock = WallClock() if cfg.clock == "wall" else BusClock()
        if isinstance(self.clock, BusClock):
            bus_clock = self.clock
            bus_clock.follow(self.bus.inbox(self.keys.sim_clock, SimClock, capacity=4))
            bus_clock.on_reset.append(self._on_clock_reset)
        self.driver = driver or driver_factory(cfg.driver.name)(DriverContext(cfg, self.bus, self.clock))
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        rid = cfg.robot_id
        self._commands = self.bus.inbox(self.keys.robot_cmd(rid), SlotCommand, capacity=8)
        self._heartbeats = self.bus.inbox(self.keys.station_heartbeat, StationHeartbeat, capacity=8)
        self._camera_fixes = self.bus.inbox(self.keys.robot_camera_fix(rid), CameraFix, capacity=8)
        self._slam_fixes = self.bus.inbox(self.keys.robot_slam_fix(rid), SlamFix, capacity=8)
        self._rejoins = self.bus.inbox(self.keys.robot_rejoin(rid), RejoinRequest, capacity=2)
        # The other robots' states, only for a law that keeps clear of its neighbours (tactical_keep).
        self._peers = self.bus.inbox(self.keys.robot_state(), RobotState, capacity=64) \
            if self.agent.listens_to_peers else None
        self.bus.subscribe(self.keys.group_cmd, GroupCommand, self._on_group)

    def _on_clock_reset(self, now: float) -> None:
        log.warning("the simulator restarted (clock back at %.2f s): holding the robot until released", now)
        with self._lock:
            for _ in self._commands.drain():       # the old run's, queued
                pass
            self.agent.on_clock_reset(now)

    def _on_group(self, _key: str, msg: GroupCommand) -> None:
        with self._lock:
            self.agent.on_group(msg, self.clock.now())
        if msg.estop:  # e-stop acts now, not at the next tick
            self._hold()

    def tick(self) -> None:
        readings = self.driver.read()
        now = self.clock.now()
        with self._lock:
            for _key, hb in self._heartbeats.drain():
                self.agent.on_heartbeat(hb, now)
            for _key, cmd in self._commands.drain():
                self.agent.on_command(cmd, now)
            for _key, fix in self._camera_fixes.drain():
                self.agent.on_camera_fix(fix)
            for _key, fix in self._slam_fixes.drain():
                self.agent.on_slam_fix(fix)
            for _key, peer in self._peers.drain() if self._peers is not None else ():
                self.agent.on_peer_state(peer, now)
            rejoin = any(self.agent.on_rejoin(req) for _key, req in self._rejoins.drain())
            out = self.agent.step(now, readings, dropped=self.bus.drops.total)
        self.driver.set_velocity(out.velocity)
        if rejoin:
            log.info("the operator asked %s back into the group: the driver takes its devices again", self.cfg.robot_id)
            self.driver.reclaim()
        self.bus.publish(self.keys.robot_state(self.cfg.robot_id), out.state, reliable=False)
        if out.scan_to_forward is not None:
            self.bus.publish(self.keys.robot_scan(self.cfg.robot_id), out.scan_to_forward, reliable=False)
        self._alive()

    def _alive(self) -> None:
        """The loop went round: pet the service watchdog, and repeat the build now and then."""
        self.notifier.pet()
        if time.monotonic() - self._info_sent >= INFO_PERIOD_S:
            self._info_sent = time.monotonic()
            self.bus.publish(self.keys.robot_info(self.cfg.robot_id), self.info())

    def info(self) -> AgentInfo:
        """This agent's build, as the station is told."""
        return AgentInfo(stamp_s=self.clock.now() if getattr(self.clock, "started", True) else 0.0, robot_id=self.cfg.robot_id,
                         version=installed_version(), driver=self.cfg.driver.name,
                         python=platform.python_version(), machine=platform.machine())

    def run(self) -> None:
        """Loop until `stop`; announces presence while running."""
        self.bus.declare_presence(self.keys.alive_agent(self.cfg.robot_id))
        self.notifier.ready(f"driving {self.cfg.robot_id} with the {self.cfg.driver.name} driver")
        run_periodic(self.clock, self.cfg.loop_hz, self._stop, self.tick, self._on_tick_error, on_wait=self._alive)
        self.notifier.stopping()
        self._hold()

    def _on_tick_error(self, exc: BaseException) -> None:
        log.error("agent tick failed (%s); holding the robot", exc, exc_info=exc)
        self._hold()

    def _hold(self) -> None:
        now = self.clock.now()
        try:
            self.driver.set_velocity(VelocityCommand(stamp_s=now, deadline_s=now + self.cfg.watchdog.timeout_s,
                                                     robot_id=self.cfg.robot_id, v_mps=0.0, omega_radps=0.0,
                                                     brake=True))
        except Exception:
            log.exception("could not command zero velocity")

    def start(self) -> None:
        self._thread = threading.Thread(target=self.run, name=f"agent-{self.cfg.robot_id}", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def close(self) -> None:
        self.stop()
        self.driver.close()
        self.bus.close()
        self.notifier.close()
