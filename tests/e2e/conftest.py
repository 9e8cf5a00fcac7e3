"""Fixtures that start the real processes (simulator, agents, fleetd) on loopback."""
from __future__ import annotations

import threading

import pytest


from agents.transport.bus import Bus
from agents.wire.keys import FleetKeys
from agents.wire.messages import CollisionEvent, RobotState, SimTruth
from sim_backends.runtime.launch import Stack
from tests.conftest import free_port, free_port_range

E2E_SPEED = 4.0
# pytest's limit for a test that waits for a whole mission: only a hang's bound (`mission_wait_s`)
MISSION_TIMEOUT_S = 900


def mission_wait_s(stack) -> float:
    """How long (wall s) to wait for the stack's mission: three times its simulated time limit at
    the stack's speed, and 90 s more.  The wall clock only bounds a hang: on a busy machine the
    simulator runs slower than its speed, and the robots, halting whenever the station's heartbeat
    is late, take longer in simulated time too (the trajectory's clock waits for them)."""
    return 3 * stack.scenario.scenario.time_limit_s / stack.speed + 90


class Observer:
    """A bus session of the test's own that records ground truth, robot states and collisions."""

    def __init__(self, stack: Stack):
        keys = FleetKeys(stack.fleet)
        # a listener only: on a secured stack, the "observer" identity may subscribe, never publish
        self.bus = Bus(stack.bus_for("observer", listen=f"tcp/127.0.0.1:{free_port()}"))
        self.lock = threading.Lock()
        self.truth: list[SimTruth] = []
        self.states: dict[str, list[RobotState]] = {}
        self.collisions: list[CollisionEvent] = []
        self.bus.subscribe(keys.sim_truth, SimTruth, self._on_truth)
        self.bus.subscribe(keys.robot_state("*"), RobotState, self._on_state)
        self.bus.subscribe(keys.sim_collision, CollisionEvent, lambda _k, m: self.collisions.append(m))

    def _on_truth(self, _k, m: SimTruth) -> None:
        with self.lock:
            self.truth.append(m)

    def _on_state(self, _k, m: RobotState) -> None:
        with self.lock:
            self.states.setdefault(m.robot_id, []).append(m)

    def latest_truth(self) -> SimTruth | None:
        with self.lock:
            return self.truth[-1] if self.truth else None

    def close(self) -> None:
        self.bus.close()


def start_stack(scenario: str, tmp_path, with_drone: bool = False, speed: float = E2E_SPEED, secure: bool = True,
                station_overrides: dict | None = None) -> Stack:
    """A scenario's processes on fresh loopback ports and a fleet name of their own, started
    (at ``speed`` times real time), on a secured bus unless ``secure`` is false; the caller
    stops them."""
    base = free_port_range(9)
    s = Stack(scenario, tmp_path / "run", base_port=base, api_port=free_port(), speed_factor=speed,
              fleet=f"e2e{base}", with_drone=with_drone, secure=secure, station_overrides=station_overrides)
    s.start()
    return s


@pytest.fixture
def stack(request, tmp_path):
    """The default scenario's processes, started; stopped afterwards.  Without the drone unless the
    test is marked ``with_drone`` (its MAVLink traffic and camera load the two cores)."""
    s = start_stack("default", tmp_path, with_drone=request.node.get_closest_marker("with_drone") is not None)
    yield s
    s.stop()


@pytest.fixture
def observer(stack):
    obs = Observer(stack)
    yield obs
    obs.close()
