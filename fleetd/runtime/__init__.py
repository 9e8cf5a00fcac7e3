"""The station's runtime (runtime layer): `station_runtime` steps the `Station` on the fleet
clock and wires it to the bus; `map_service` builds the global map on its own thread from a
frame source; `drone_supervisor` flies the drone behaviours over a `DroneLink`.

Belongs here: threads, locks, clocks, callbacks from adapters.  Not here: decisions (the
station's components, `fleetd.station`) or protocols (the adapters: `fleetd.api`,
`fleetd.drone`, `fleetd.frames`).
"""
LAYER = "runtime"
