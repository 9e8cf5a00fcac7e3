"""The planner's tables built in a thread beside the station's loop (`fleetd.planning.route.TableBuild`).

The landmarks' Dijkstra and the jump table's sweeps are ``nogil`` numba kernels, so the loop
runs on beside the build.  The station gets `run_beside` from its runtime (and `fleetd replay`
from its own): the station itself starts no threads.
"""
from __future__ import annotations

import threading
import time

from fleetd.planning.route import TableBuild


def run_beside(build: TableBuild) -> threading.Thread:
    """Start ``build`` in a daemon thread, timing it into ``build.seconds``; the thread."""
    def body() -> None:
        t0 = time.perf_counter()
        build.run()
        build.seconds = time.perf_counter() - t0

    thread = threading.Thread(target=body, name="planning-tables", daemon=True)
    thread.start()
    return thread
