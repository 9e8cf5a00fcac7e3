"""Robot drivers (adapter layer): the `RobotDriver` interface and registry (`driver`) and the
built-in drivers; importing this package registers them in `agents.drivers.driver.DRIVERS`.

Belongs here: whatever talks to a robot's hardware (or the simulator standing in for it)
and its device protocol.  Not here: what the agent does with the readings (`agents.agent`).
"""
from agents.drivers import mavlink_rover, parts, sim_bus  # noqa: F401

LAYER = "adapter"
