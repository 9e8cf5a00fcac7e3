"""Scenario files (config layer): the scenario format (`scenario`, docs/scenario.md) and the
station and agent configs a scenario implies (`process_configs`)."""
LAYER = "config"
