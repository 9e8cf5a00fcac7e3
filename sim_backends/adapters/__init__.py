"""The simulator's faces to the rest of the system (adapter layer): the simulated drone's
MAVLink 2 vehicle (`mavlink_vehicle`, `mavlink_telemetry`) and the in-process `RobotDriver`
(`inprocess_driver`).

Belongs here: protocols spoken as the real devices speak them.  Not here: the simulated
state behind them (`sim_backends.world`).
"""
LAYER = "adapter"
