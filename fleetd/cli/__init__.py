"""Command-line tools of the station (runtime layer): ``fleetd`` itself (`main`), ``fleetd map``
(`map`, `map_build`: recorded flights) and ``fleetd plan`` (`plan`: the Moving AI benchmark).

Belongs here: argument parsing, reading and writing files, exit codes.  Not here: anything a
test would want to call without a command line (put it in its layer and call it from here).
"""
LAYER = "runtime"
