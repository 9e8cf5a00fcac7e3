"""Built-in robot drivers; importing this package registers them in `agents.drivers.driver.DRIVERS`."""
from agents.drivers import sim_bus  # noqa: F401

LAYER = "adapter"
