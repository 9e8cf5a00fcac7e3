"""`RplidarScanner`: a Slamtec RPLIDAR A1/A2 on a serial port, turned into the wire's `LidarScan`.

The protocol (Slamtec's "RPLIDAR Interface Protocol"), implemented here on pyserial:
a request is ``0xA5, command`` (with a payload: ``size, payload, XOR checksum``); an answer
starts with a 7-byte descriptor ``0xA5 0x5A``, a 30-bit length and 2-bit mode, and a type.
Start-up: STOP, then GET_HEALTH (an Error status gets one RESET and a second look; still
Error is a fault), GET_INFO, the motor (DTR low on an A1's USB adapter, SET_MOTOR_PWM on an
A2), then SCAN; from then on 5-byte nodes stream: ``quality << 2 | !S << 1 | S``, the angle
in 1/64 degree with a check bit, the distance in 1/4 mm; S marks a new revolution.

Why not a package: ``rplidar`` (2017) is unmaintained; its maintained fork
``adafruit-circuitpython-rplidar`` drives the A1 motor by DTR in its constructor
unconditionally (failing on any port without modem lines) and raises on every short read
instead of resynchronising on the next node.  A node that fails its check bits here is
skipped byte by byte until the stream is in step again (counted in ``bad_nodes``).

Angles: the device counts clockwise from its front; the scan is counter-clockwise in the
robot's base frame, from the mounting pose (``[driver.parts.lidar.mount]``).
"""
from __future__ import annotations

import logging
import math
import struct
import threading
import time

import numpy as np

from agents.config.drivers import MountPose, RplidarConfig
from agents.drivers.device_loop import DeviceFault, DeviceLoop
from agents.runtime.clock import Clock
from agents.wire.messages import LidarScan

log = logging.getLogger(__name__)

SYNC, SYNC2 = 0xA5, 0x5A
STOP, RESET, SCAN, GET_INFO, GET_HEALTH, SET_PWM = 0x25, 0x40, 0x20, 0x50, 0x52, 0xF0
HEALTH = {0: "good", 1: "warning", 2: "error"}
MIN_SAMPLES = 30              # fewer in a revolution: not a scan (the motor spinning up)


def request(cmd: int, payload: bytes = b"") -> bytes:
    """A request's bytes: ``A5 cmd`` or ``A5 cmd size payload checksum``."""
    if not payload:
        return bytes((SYNC, cmd))
    body = bytes((SYNC, cmd, len(payload))) + payload
    check = 0
    for b in body:
        check ^= b
    return body + bytes((check,))


def parse_descriptor(raw: bytes) -> tuple[int, int, int]:
    """(length, send mode, data type) of a 7-byte response descriptor."""
    if len(raw) != 7 or raw[0] != SYNC or raw[1] != SYNC2:
        raise DeviceFault(f"bad response descriptor {raw.hex()}")
    word = struct.unpack("<I", raw[2:6])[0]
    return word & 0x3FFFFFFF, word >> 30, raw[6]


def decode_node(raw: bytes) -> tuple[bool, int, float, float] | None:
    """(new revolution, quality, angle deg clockwise, distance m) of a 5-byte node, None if its
    check bits are wrong (the stream is out of step)."""
    s, ns, check = raw[0] & 1, (raw[0] >> 1) & 1, raw[1] & 1
    if s == ns or check != 1:
        return None
    angle = ((raw[1] >> 1) | (raw[2] << 7)) / 64.0
    distance = (raw[3] | (raw[4] << 8)) / 4000.0
    return bool(s), raw[0] >> 2, angle, distance


def scan_from_samples(angles_deg: np.ndarray, ranges_m: np.ndarray, mount: MountPose, beams: int,
                      range_min_m: float, range_max_m: float) -> np.ndarray:
    """One revolution's returns (device angles clockwise in degrees, ranges m; 0 = no return)
    as ``beams`` ranges, beam k pointing at -pi + k 2pi/beams counter-clockwise in the base
    frame; each return goes to the beam nearest its direction, the nearest return per beam,
    +inf where none."""
    ok = (ranges_m >= max(range_min_m, 1e-3)) & (ranges_m <= range_max_m)
    theta = mount.yaw_rad - np.radians(angles_deg[ok])
    x = mount.x_m + ranges_m[ok] * np.cos(theta)
    y = mount.y_m + ranges_m[ok] * np.sin(theta)
    r = np.hypot(x, y)
    k = np.rint((np.arctan2(y, x) + math.pi) / (2 * math.pi) * beams).astype(int) % beams
    out = np.full(beams, np.inf)
    np.minimum.at(out, k, r)
    return out


class RplidarScanner(DeviceLoop):
    def __init__(self, cfg: RplidarConfig, clock: Clock, robot_id: str):
        super().__init__(f"lidar {cfg.port}", 0.01)
        self.cfg = cfg
        self.clock = clock
        self.robot_id = robot_id
        self._lock = threading.Lock()
        self._scan: LidarScan | None = None
        self._ser = None
        self._buf = b""
        self._angles: list[float] = []
        self._ranges: list[float] = []
        self._rev_start: float | None = None
        self._last_scan_at = 0.0          # wall clock (monotonic): a device's silence is the wall's
        self._scans_since_open = 0
        self.bad_nodes = 0
        self.scans = 0
        self.info = ""

    def latest(self) -> LidarScan | None:
        """The newest complete scan since the last call, if any."""
        with self._lock:
            scan, self._scan = self._scan, None
        return scan

    # -- the device thread --
    def _read_exact(self, n: int) -> bytes:
        data = self._ser.read(n)
        if len(data) != n:
            raise DeviceFault(f"the lidar answered {len(data)} of {n} bytes")
        return data

    def _ask(self, cmd: int, length: int, dtype: int) -> bytes:
        self._ser.reset_input_buffer()
        self._ser.write(request(cmd))
        got_len, _mode, got_type = parse_descriptor(self._read_exact(7))
        if got_len != length or got_type != dtype:
            raise DeviceFault(f"unexpected answer to {cmd:#04x}: length {got_len}, type {got_type:#04x}")
        return self._read_exact(length)

    def health(self) -> tuple[str, int]:
        raw = self._ask(GET_HEALTH, 3, 0x06)
        return HEALTH.get(raw[0], f"status {raw[0]}"), raw[1] | (raw[2] << 8)

    def open(self) -> None:
        import serial

        self._ser = serial.Serial(self.cfg.port, self.cfg.baud, timeout=0.2)
        self._ser.write(request(STOP))
        self.clock_sleep(0.01)
        status, code = self.health()
        if status == "error":
            log.warning("%s: health error %#06x: resetting it", self.fault.device, code)
            self._ser.write(request(RESET))
            self.clock_sleep(0.5)                   # it reboots and prints its banner
            self._ser.reset_input_buffer()
            status, code = self.health()
            if status == "error":
                raise DeviceFault(f"unhealthy (protection stop, error code {code:#06x})")
        info = self._ask(GET_INFO, 20, 0x04)
        self.info = f"model {info[0]:#04x}, firmware {info[2]}.{info[1]:02d}, hardware {info[3]}"
        if self.cfg.motor == "dtr":
            self._ser.dtr = False                   # the A1 adapter's motor enable is active low
        elif self.cfg.motor == "pwm":
            self._ser.write(request(SET_PWM, struct.pack("<H", self.cfg.motor_pwm)))
        self._ser.reset_input_buffer()
        self._ser.write(request(SCAN))
        length, mode, dtype = parse_descriptor(self._read_exact(7))
        if (length, mode, dtype) != (5, 1, 0x81):
            raise DeviceFault(f"scan refused: descriptor length {length}, mode {mode}, type {dtype:#04x}")
        self._buf, self._angles, self._ranges, self._rev_start = b"", [], [], None
        self._last_scan_at = time.monotonic()
        self._scans_since_open = 0
        log.info("%s: %s, health %s, scanning", self.fault.device, self.info, status)

    def clock_sleep(self, seconds: float) -> None:
        threading.Event().wait(seconds)

    def close_device(self) -> None:
        if self._ser is not None:
            self._ser.close()
            self._ser = None

    def on_stop(self) -> None:
        self._ser.write(request(STOP))
        if self.cfg.motor == "pwm":
            self._ser.write(request(SET_PWM, struct.pack("<H", 0)))

    def delivering(self) -> bool:
        return self._scans_since_open > 0

    def cycle(self) -> None:
        waiting = self._ser.in_waiting
        data = self._ser.read(max(waiting, 5))
        now = self.clock.now()
        silent = time.monotonic() - self._last_scan_at
        if silent > self.cfg.stale_after_s:
            raise DeviceFault(f"no scan for {silent:.1f} s")
        self._buf += data
        buf, i = self._buf, 0
        while len(buf) - i >= 5:
            node = decode_node(buf[i:i + 5])
            if node is None:
                self.bad_nodes += 1
                i += 1                          # out of step: look for the next node
                continue
            i += 5
            new, quality, angle, dist = node
            if new:
                self._finish_revolution(now)
                self._rev_start = now
            self._angles.append(angle)
            self._ranges.append(dist if quality > 0 else 0.0)
        self._buf = buf[i:]

    def _finish_revolution(self, now: float) -> None:
        if len(self._angles) >= MIN_SAMPLES and self._rev_start is not None:
            c = self.cfg
            ranges = scan_from_samples(np.asarray(self._angles), np.asarray(self._ranges), c.mount, c.beams,
                                       c.range_min_m, c.range_max_m)
            stamp = 0.5 * (self._rev_start + now)      # the middle of the revolution
            scan = LidarScan(stamp_s=stamp, robot_id=self.robot_id, angle_min_rad=-math.pi,
                             angle_increment_rad=2 * math.pi / c.beams, range_max_m=c.range_max_m,
                             ranges_m=tuple(ranges.tolist()))
            with self._lock:
                self._scan = scan
            self.scans += 1
            self._scans_since_open += 1
            self._last_scan_at = time.monotonic()
        self._angles, self._ranges = [], []
