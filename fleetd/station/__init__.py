"""The station's components (component layer): `Station` and the concerns it composes, each
stepped with ``now``, wire messages in and out, no I/O.

Belongs here: what the ground station decides and remembers between ticks.  Not here: the
bus, threads, clocks and HTTP (`fleetd.runtime`, `fleetd.api`), or the algorithms the
concerns call (`fleetd.coordinator`, `fleetd.formation`, `fleetd.planning`, `fleetd.mapping`).
"""
from fleetd.station.station import CommandRefused, Station, StationOutput

LAYER = "component"

__all__ = ["CommandRefused", "Station", "StationOutput"]
