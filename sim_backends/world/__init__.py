"""The simulated world (component layer): `SimWorld` (robots, sensors, collisions), the
ArduCopter-like `autopilot`, the drone's `camera_feed` and the mission `metrics` from ground
truth, all stepped on a simulated clock with seeded randomness.

Belongs here: simulated state stepped with ``dt``.  Not here: the bus, MAVLink sockets,
wall clocks (`sim_backends.runtime`, `sim_backends.adapters`).
"""
from sim_backends.world.world import SimWorld

LAYER = "component"

__all__ = ["SimWorld"]
