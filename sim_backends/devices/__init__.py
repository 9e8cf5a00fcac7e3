"""Device emulators (adapter layer): the hardware a robot board talks to, emulated on a
pseudo-terminal and driven by the simulated world, speaking each device's documented protocol
byte for byte: a RoboClaw motor controller (`roboclaw`), a Slamtec RPLIDAR (`rplidar`), and a
GNSS receiver's NMEA sentences into a real gpsd (`gnss`).  `pty_port` is the cable.

Belongs here: device protocols as the device speaks them, and their failure modes.  Not here:
the drivers that talk to them (`agents.drivers`), the world (`sim_backends.world`).
"""

LAYER = "adapter"
