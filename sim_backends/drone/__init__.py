"""The simulated accompanying drone: multirotor dynamics, battery, an ArduCopter-like
autopilot (`autopilot`) and its MAVLink 2 face (`mavlink_vehicle`)."""
