"""Built-in robot drivers; importing this package registers them in `agents.driver.DRIVERS`."""
from agents.drivers import sim_bus  # noqa: F401
