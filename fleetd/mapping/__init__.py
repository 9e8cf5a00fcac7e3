"""Maps of the terrain: obstacle polygons and the prior world map (mosaic and grids come later)."""

LAYER = "algorithm"
