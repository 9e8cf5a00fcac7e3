"""The in-process runtime's speed factor, beside the bare simulator's in the same run."""
from __future__ import annotations

import time

import numpy as np

from sim_backends.runtime.inprocess import InProcessRuntime
from sim_backends.config.scenario import load_scenario
from sim_backends.world import SimWorld


def run(repeats: int = 3) -> list[dict]:
    sc = load_scenario("default")
    factors, sim_times = [], []
    for _ in range(repeats):
        m = InProcessRuntime(sc).run()
        factors.append(m.speed_factor)
        sim_times.append(m.sim_time_s)
    # Reference: the simulator alone (physics + sensors, no agents, no station) over the same simulated time.
    world = SimWorld(sc, np.random.default_rng(0))
    steps = int(np.median(sim_times) * sc.clock.physics_hz)
    t0 = time.perf_counter()
    for _ in range(steps):
        world.step(1.0 / sc.clock.physics_hz)
    world_factor = steps / sc.clock.physics_hz / (time.perf_counter() - t0)
    f = float(np.median(factors))
    return [{
        "key": "speed_factor", "figure": "in-process runtime speed factor, default scenario (x real time)",
        "value": round(f, 1), "unit": "x", "target": ">= 20",
        "reference": "simulator alone, same simulated time", "reference_value": round(world_factor, 1),
        "ratio": round(f / world_factor, 3),
    }]
