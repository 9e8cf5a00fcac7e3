"""fleetd: the ground-station daemon of a drone-guided robot group.

Layers (see the README): algorithms in `fleetd.mapping`, `fleetd.planning`,
`fleetd.formation`, `fleetd.coordinator` (pure, no I/O, no clock); the `Station`
component (`fleetd.station`) that steps them; the distributed runtime (`fleetd.runtime.station_runtime`)
that wires the station to Zenoh and the API (`fleetd.api`).
"""
