"""Formations (S9, S10, S12; algorithm layer): the shape library and its symmetry, Pólya
enumeration of configurations, the auction assignment, the choice of shape from the room
ahead, slots along the trail, and re-forming without collisions.

Belongs here: pure algorithms on positions and shapes.  Not here: the group as the station
commands it (`fleetd.station.group`, `group_formation`, `reform_motion`).
"""

LAYER = "algorithm"
