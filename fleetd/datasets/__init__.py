"""Readers of recorded and published data sets (adapter layer): files in, the algorithms'
values out (the Moving AI benchmark's maps and problems, `movingai`; CARMEN lidar logs, `carmen`).

Belongs here: opening and reading files of a known format.  Not here: parsing rules that
need no file (those sit beside their algorithm, e.g. `fleetd.planning.movingai`).
"""
LAYER = "adapter"
