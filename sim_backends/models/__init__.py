"""Physical models of the simulator (algorithm layer): unicycle kinematics, the 2D lidar's
ray casting, multirotor dynamics, the battery, the autopilot's parameter set and the nadir
camera's rendering.

Belongs here: pure, seeded functions of the simulated state.  Not here: the world's state
(`sim_backends.world`), MAVLink (`sim_backends.adapters`).
"""
LAYER = "algorithm"
