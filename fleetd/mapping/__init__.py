"""Maps of the terrain (algorithm layer): registration (S1), the mosaic (S2), Douglas–Peucker and
polygons, occupancy grids (S3), the georeference, the planning layer of what the lidar and the
drone map saw, the prior world map, and the `Frame` value the frame sources produce.

Belongs here: pure functions and value objects of images, grids and polygons.  Not here: the
stateful builder that places frames as they come (`fleetd.station.map_builder`), threads
(`fleetd.runtime.map_service`), frame sources (`fleetd.frames`).
"""

LAYER = "algorithm"
