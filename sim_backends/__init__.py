"""The simulated backend: world, robots and sensors that replace the hardware under the same contracts.

Packages by layer (docs/architecture.md): algorithms `models` (kinematics, lidar, drone
dynamics, battery, camera rendering); config `config` (scenarios); component `world` (the
world stepped on a simulated clock, the autopilot, the camera feed, the metrics); adapters
`adapters` (the drone's MAVLink face, the in-process driver); runtime `runtime` (the
simulator on the bus, the in-process runtime, the stack launcher) and `cli` (``fleet-sim``).
No module sits here at the top: each lives in the package of its layer.
"""
