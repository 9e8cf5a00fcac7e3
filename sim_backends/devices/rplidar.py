"""`RplidarEmulator`: a Slamtec RPLIDAR A2 (standard scan mode) on a pty.

Written from Slamtec's "RPLIDAR Interface Protocol and Application Notes":

* requests ``0xA5, cmd`` or, with a payload, ``0xA5, cmd, size, payload, XOR checksum``
  (a payload request whose checksum is wrong is ignored); STOP 0x25, RESET 0x40 (the core
  reboots: scanning stops and it prints its start-up banner), SCAN 0x20 / FORCE_SCAN 0x21,
  GET_INFO 0x50, GET_HEALTH 0x52, SET_MOTOR_PWM 0xF0 (A2: the motor spins only with a PWM
  above zero, and no samples come while it is stopped);
* answers: a descriptor ``A5 5A`` + 30-bit length | 2-bit mode << 30 (little-endian) + type,
  then the data; a scan streams 5-byte nodes, the first of each revolution with S = 1;
* angles clockwise from the device's front, in 1/64 degree; distances in 1/4 mm; a beam with
  no return is distance 0, quality 0.

The ranges are the simulated lidar's (`on_scan` with the world's scan in the robot's base
frame; the device sits at the base origin, turned by ``mount_yaw_rad``).  Failure modes:
`set_health` (2 = error: protection stop, no samples, a reset does not clear it) and the
cable (`port.unplug`).
"""
from __future__ import annotations

import math
import struct
import threading

import numpy as np

from sim_backends.devices.pty_port import PtyDevice, PtyPort

BANNER = b"RP LIDAR System.\r\nFirmware Ver 1.29 - rtm, HW Ver 7\r\nModel: 28\r\n"
MODEL, FW_MAJOR, FW_MINOR, HARDWARE = 0x28, 1, 29, 7
SERIAL = bytes(range(0x10, 0x20))
QUALITY = 47


def descriptor(length: int, mode: int, dtype: int) -> bytes:
    return bytes((0xA5, 0x5A)) + struct.pack("<I", length | (mode << 30)) + bytes((dtype,))


def node(new: bool, quality: int, angle_deg: float, distance_m: float) -> bytes:
    a = int(round(angle_deg * 64.0)) % (360 * 64)
    d = min(int(round(distance_m * 4000.0)), 0xFFFF)
    return bytes(((quality << 2) | ((not new) << 1) | int(new), ((a & 0x7F) << 1) | 1, a >> 7, d & 0xFF, d >> 8))


class RplidarEmulator(PtyDevice):
    def __init__(self, port: PtyPort, mount_yaw_rad: float = 0.0, needs_pwm: bool = True):
        super().__init__(port, "rplidar-emulator")
        self.mount_yaw_rad = mount_yaw_rad
        self.needs_pwm = needs_pwm
        self._lock = threading.Lock()
        self.scanning = False
        self.pwm = 0
        self.health_status, self.health_code = 0, 0
        self.revolutions = 0
        self.requests = 0

    def set_health(self, status: int, code: int = 0) -> None:
        """0 good, 1 warning, 2 error (protection stop: scanning ends, samples stop)."""
        with self._lock:
            self.health_status, self.health_code = status, code
            if status == 2:
                self.scanning = False

    # -- the world's side --
    def on_scan(self, angle_min_rad: float, angle_increment_rad: float, ranges_m) -> None:
        """One revolution of the simulated lidar (base frame, counter-clockwise): streamed as nodes."""
        with self._lock:
            if not self.scanning or (self.needs_pwm and self.pwm == 0) or self.health_status == 2:
                return
        ranges = np.asarray(ranges_m, dtype=float)
        theta = angle_min_rad + angle_increment_rad * np.arange(len(ranges))
        device = np.degrees(self.mount_yaw_rad - theta) % 360.0
        order = np.argsort(device)
        out = bytearray()
        for j, k in enumerate(order):
            r = ranges[k]
            hit = math.isfinite(r) and r > 0
            out += node(j == 0, QUALITY if hit else 0, float(device[k]), float(r) if hit else 0.0)
        self.revolutions += 1
        self.port.write(bytes(out))

    # -- the serial side --
    def _serve(self) -> None:
        buf = b""
        while not self._stop.is_set():
            data = self.port.read(0.01)
            if not data:
                continue
            buf += data
            while True:
                used = self._request(buf)
                if used == 0:
                    break
                buf = buf[used:]

    def _request(self, buf: bytes) -> int:
        start = buf.find(b"\xa5")
        if start < 0:
            return len(buf)
        if start > 0:
            return start                          # noise before a request
        if len(buf) < 2:
            return 0
        cmd = buf[1]
        if cmd & 0x80:                            # with a payload
            if len(buf) < 3 or len(buf) < 4 + buf[2]:
                return 0
            size = buf[2]
            body, check = buf[:3 + size], buf[3 + size]
            x = 0
            for b in body:
                x ^= b
            if x == check:
                self._payload_command(cmd, body[3:])
            return 4 + size
        self._command(cmd)
        return 2

    def _payload_command(self, cmd: int, payload: bytes) -> None:
        self.requests += 1
        if cmd == 0xF0 and len(payload) == 2:
            self.pwm = min(struct.unpack("<H", payload)[0], 1023)

    def _command(self, cmd: int) -> None:
        self.requests += 1
        with self._lock:
            if cmd == 0x25:
                self.scanning = False
            elif cmd == 0x40:
                self.scanning = False
                self.pwm = 0
                threading.Timer(0.005, self.port.write, (BANNER,)).start()
            elif cmd == 0x52:
                self.port.write(descriptor(3, 0, 0x06) + struct.pack("<BH", self.health_status, self.health_code))
            elif cmd == 0x50:
                self.port.write(descriptor(20, 0, 0x04) + bytes((MODEL, FW_MINOR, FW_MAJOR, HARDWARE)) + SERIAL)
            elif cmd in (0x20, 0x21):
                if self.health_status == 2:
                    return                        # protection stop: no scan
                self.port.write(descriptor(5, 1, 0x81))
                self.scanning = True
