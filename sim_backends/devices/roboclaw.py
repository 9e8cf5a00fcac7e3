"""`RoboClawEmulator`: a Basicmicro RoboClaw 2x15A in packet-serial mode, on a pty.

Written from Basicmicro's RoboClaw user manual (packet serial), not from any driver:

* a packet is ``address, command, data..., CRC16`` (CRC-16/XMODEM: polynomial 0x1021, initial
  0, over address, command and data, big-endian on the wire; every multi-byte value is
  big-endian).  A write is answered by one byte 0xFF once its CRC checks; a packet with a
  bad CRC is dropped without an answer.  A read is sent as ``address, command`` alone and
  answered with its data and the CRC of address, command and data;
* a packet for another address, or an unknown command, is ignored; a packet left
  incomplete for ``FRAME_GAP_S`` is dropped (the controller's packet timeout);
* the "Serial Timeout" setting (command 14, 0.1 s steps, 0 = off): with no valid packet for
  that long, both motors stop;
* the commands a differential base needs: 14/15 set/read the serial timeout, 16/17 read an
  encoder (count and status byte), 18/19 read a speed, 20 reset the encoders, 21 the
  firmware string, 24 the main battery (0.1 V), 35/36/37 signed speeds, 38/39/40 speeds
  with acceleration, 78 both encoders, 79 both instantaneous speeds, 90 the status.

The wheels are the simulated robot's: `motion` gives the body velocity the motors ask for
(the world drives the robot with it), `on_odometry` turns the world's odometry increments
into encoder counts.  Failure modes for tests: replies with a bad CRC (`corrupt_replies`),
no replies (`mute_replies`), an error bit (`set_error`), and the cable (`port.unplug`).
"""
from __future__ import annotations

import math
import struct
import threading
import time

from sim_backends.devices.pty_port import PtyDevice, PtyPort

FRAME_GAP_S = 0.01
FIRMWARE = b"USB Roboclaw 2x15a v4.2.8\n\x00"
# Data bytes each write command carries (before its CRC).
WRITES = {14: 1, 20: 0, 35: 4, 36: 4, 37: 8, 38: 8, 39: 8, 40: 12}
READS = {15, 16, 17, 18, 19, 21, 24, 78, 79, 90}


def crc16(data: bytes, crc: int = 0) -> int:
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


class RoboClawEmulator(PtyDevice):
    def __init__(self, port: PtyPort, address: int = 0x80, counts_per_m: float = 1000.0, track_m: float = 0.4,
                 m1_side: str = "left", battery_v: float = 12.3, clock=time.monotonic):
        super().__init__(port, "roboclaw-emulator")
        self.address = address
        self.counts_per_m = counts_per_m
        self.track_m = track_m
        self.m1_side = m1_side
        self.battery_v = battery_v
        self.clock = clock
        self._lock = threading.Lock()
        self.speed = [0.0, 0.0]          # commanded, counts/s (M1, M2)
        self.accel = [0.0, 0.0]          # counts/s^2, 0 = the controller's default
        self.encoder = [0.0, 0.0]        # counts
        self.timeout_s = 0.0
        self.error_bits = 0
        self._last_packet = clock()
        self._corrupt = 0
        self._mute = 0
        self.packets = 0                 # valid packets handled
        self.bad_crc = 0                 # packets dropped for their CRC
        self.timed_out = 0               # times the serial timeout stopped the motors

    # -- failure modes --
    def corrupt_replies(self, n: int) -> None:
        """The next ``n`` replies carry a wrong CRC (noise on the line)."""
        self._corrupt = n

    def mute_replies(self, n: int) -> None:
        """The next ``n`` packets get no reply at all."""
        self._mute = n

    def set_error(self, bits: int) -> None:
        """Status bits (command 90's low word): 0x0001 e-stop, 0x1000 M1 over current, ..."""
        self.error_bits = bits

    # -- the world's side --
    def motion(self) -> tuple[float, float, bool]:
        """The body velocity (m/s, rad/s) the motors drive at now, and whether they are stopped
        (a zero command, an error, or the serial timeout)."""
        with self._lock:
            self._check_timeout()
            m1, m2 = self.speed if not self.error_bits else (0.0, 0.0)
        left, right = (m1, m2) if self.m1_side == "left" else (m2, m1)
        left, right = left / self.counts_per_m, right / self.counts_per_m
        stopped = m1 == 0.0 and m2 == 0.0
        return 0.5 * (left + right), (right - left) / self.track_m, stopped

    def on_odometry(self, ds_m: float, dyaw_rad: float) -> None:
        """The robot moved ``ds_m`` forward and turned ``dyaw_rad``: the wheels' encoders count it."""
        dl, dr = ds_m - 0.5 * self.track_m * dyaw_rad, ds_m + 0.5 * self.track_m * dyaw_rad
        d1, d2 = (dl, dr) if self.m1_side == "left" else (dr, dl)
        with self._lock:
            self.encoder[0] += d1 * self.counts_per_m
            self.encoder[1] += d2 * self.counts_per_m

    def _check_timeout(self) -> None:
        if self.timeout_s > 0 and self.clock() - self._last_packet > self.timeout_s and any(self.speed):
            self.speed = [0.0, 0.0]
            self.timed_out += 1

    # -- the serial side --
    def _serve(self) -> None:
        buf = b""
        last_byte = self.clock()
        while not self._stop.is_set():
            data = self.port.read(0.005)
            now = self.clock()
            if data:
                if buf and now - last_byte > FRAME_GAP_S:
                    buf = b""                      # an old half packet: the controller gave up on it
                buf += data
                last_byte = now
            elif buf and now - last_byte > FRAME_GAP_S:
                buf = b""
            while buf:
                used = self._packet(buf)
                if used == 0:
                    break                          # incomplete: wait for more bytes
                buf = buf[used:]
            with self._lock:
                self._check_timeout()

    def _packet(self, buf: bytes) -> int:
        """Handle the packet at the start of ``buf``; the bytes it used (0: it is not complete)."""
        if len(buf) < 2:
            return 0
        addr, cmd = buf[0], buf[1]
        if cmd in READS:
            if addr == self.address:
                self._answer(cmd, buf[:2])
            return 2
        if cmd not in WRITES:
            return len(buf)                        # unknown: the rest is ignored
        n = 2 + WRITES[cmd] + 2
        if len(buf) < n:
            return 0
        packet = buf[:n]
        if addr != self.address:
            return n
        if struct.unpack(">H", packet[-2:])[0] != crc16(packet[:-2]):
            self.bad_crc += 1
            return n
        self._write(cmd, packet[2:-2])
        self._reply(b"\xff", crc=False)
        return n

    def _reply(self, data: bytes, crc: bool = True, head: bytes = b"") -> None:
        if self._mute > 0:
            self._mute -= 1
            return
        if crc:
            value = crc16(head + data)
            if self._corrupt > 0:
                self._corrupt -= 1
                value ^= 0x5A5A
            data += struct.pack(">H", value)
        self.port.write(data)

    def _write(self, cmd: int, d: bytes) -> None:
        with self._lock:
            self.packets += 1
            self._last_packet = self.clock()
            if cmd == 14:
                self.timeout_s = d[0] / 10.0
            elif cmd == 20:
                self.encoder = [0.0, 0.0]
            elif cmd in (35, 36):
                self.speed[cmd - 35] = float(struct.unpack(">i", d)[0])
            elif cmd == 37:
                self.speed = [float(v) for v in struct.unpack(">ii", d)]
            elif cmd in (38, 39):
                accel, speed = struct.unpack(">Ii", d)
                self.speed[cmd - 38], self.accel[cmd - 38] = float(speed), float(accel)
            elif cmd == 40:
                accel, s1, s2 = struct.unpack(">Iii", d)
                self.speed, self.accel = [float(s1), float(s2)], [float(accel)] * 2

    def _answer(self, cmd: int, head: bytes) -> None:
        with self._lock:
            self.packets += 1
            self._last_packet = self.clock()
            enc = [int(math.floor(e)) & 0xFFFFFFFF for e in self.encoder]
            speed = [int(s) if not self.error_bits else 0 for s in self.speed]
            data = {
                15: lambda: bytes([int(round(self.timeout_s * 10))]),
                16: lambda: struct.pack(">IB", enc[0], 0),
                17: lambda: struct.pack(">IB", enc[1], 0),
                18: lambda: struct.pack(">iB", speed[0], 0),
                19: lambda: struct.pack(">iB", speed[1], 0),
                21: lambda: FIRMWARE,
                24: lambda: struct.pack(">H", int(round(self.battery_v * 10))),
                78: lambda: struct.pack(">II", *enc),
                79: lambda: struct.pack(">ii", *speed),
                90: lambda: struct.pack(">I", self.error_bits),
            }[cmd]()
        self._reply(data, head=head)
