"""The simulated backend: world, robots and sensors that replace the hardware under the same contracts.

`world` steps the physics and sensors (pure, seeded); `server` puts each simulated robot
on the bus as a driver would see hardware; `inprocess` runs simulator, agents and station
in one process on a simulated clock; `launch` starts the distributed stack.
"""
