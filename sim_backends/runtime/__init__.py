"""The simulator's runtimes (runtime layer): the in-process runtime (`inprocess`: everything
in one process on a simulated clock), the simulator process on the bus (`server`), the
launcher of the whole distributed stack (`launch`) and the simulated drone as a process
(`drone_runner`, `simulated_drone`).

Belongs here: clocks, threads, processes and the wiring of components to adapters.  Not
here: the simulated state (`sim_backends.world`) or its physics (`sim_backends.models`).
"""
LAYER = "runtime"
