"""Formations (S9, S10, S12): the shape library and its symmetry, Pólya enumeration of
configurations, the auction assignment, the choice of shape from the room ahead, and
re-forming without collisions.  Pure algorithms; the station's use of them is in
`fleetd.station.group_formation` and `fleetd.station.reform_motion`."""

LAYER = "algorithm"
