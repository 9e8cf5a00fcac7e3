"""Formations (S9, S10, S12): the shape library and its symmetry, Pólya enumeration of
configurations, the auction assignment, the choice of shape from the room ahead, and
re-forming without collisions.  Pure algorithms; the station's use of them is in
`fleetd.group_formation` and `fleetd.reform_motion`."""
