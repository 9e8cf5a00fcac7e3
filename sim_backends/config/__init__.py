"""Scenario files (config layer): the scenario format (`scenario`, docs/scenario.md) and the
station and agent configs a scenario implies (`process_configs`).

Belongs here: pydantic models of scenarios and their mapping onto the processes' configs.
Not here: the world they describe, stepped (`sim_backends.world`).
"""
LAYER = "config"
