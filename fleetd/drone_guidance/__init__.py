"""Where the drone flies (algorithm layer): the survey lawnmower over an area (`survey`) and
the escort station-keeping point over the group (`escort`).

Belongs here: pure geometry of flight patterns.  Not here: the MAVLink link (`fleetd.drone`)
or the thread that flies them (`fleetd.runtime.drone_supervisor`).
"""
LAYER = "algorithm"
