"""The agent's runtime (runtime layer): `agent_runtime` wires an `Agent` to the bus, its
driver and a clock; `clock` holds the wall clock and the simulator's clock heard on the bus.

Belongs here: threads, clocks, the loop.  Not here: decisions (the component) or encodings
(the adapters).
"""
LAYER = "runtime"
