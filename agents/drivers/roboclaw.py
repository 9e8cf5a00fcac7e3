"""`RoboClawMotor`: a differential base on a Basicmicro RoboClaw, in packet-serial mode.

The packet-serial protocol (address, command, data, CRC16-CCITT; a write answered by
0xFF, a read by its data and a CRC) is spoken by Basicmicro's own Python library,
``basicmicro``; this module adds the robot around it:

* on open: the controller's serial timeout is set (``serial_timeout_s``), so that the
  controller stops both motors by itself when the agent dies or the cable goes; the
  encoders are read as they are (odometry starts from the first reading);
* every ``1 / poll_hz``: the wheel speeds of the agent's latest command go out as
  counts/s with an acceleration (MIXEDSPEEDACCEL, command 40), zero once the command's
  deadline has passed; both encoder counters are read (command 78) into odometry; once a
  second, the main battery (24) and the error status (90);
* a reply with a bad CRC or none is tried again by the library; ``max_failures``
  exchanges in a row that fail make it a fault, as does a port that fails (unplugged),
  or an error bit set on the controller (e-stop, over-current, temperature, battery).
"""
from __future__ import annotations

import logging
import threading

from agents.config.drivers import RoboClawConfig
from agents.drivers.device_loop import DeviceFault, DeviceLoop
from agents.drivers.diff_drive import EncoderOdometry, WheelGeometry
from agents.runtime.clock import Clock
from agents.wire.messages import Odometry, VelocityCommand

log = logging.getLogger(__name__)
# The library logs every failed exchange and every close; the fault latch says it once, for the operator.
logging.getLogger("basicmicro").setLevel(logging.ERROR)

# The error bits of command 90's low 16 bits that stop the robot (Basicmicro's list).
ERRORS = {0x0001: "e-stop", 0x0002: "temperature 1", 0x0004: "temperature 2", 0x0008: "main battery high",
          0x0010: "logic battery high", 0x0020: "logic battery low", 0x0100: "M1 speed error",
          0x0200: "M2 speed error", 0x0400: "M1 position error", 0x0800: "M2 position error",
          0x1000: "M1 over current", 0x2000: "M2 over current", 0x4000: "main battery low"}
SLOW_EVERY_S = 1.0       # battery and error status


def _signed32(v: int) -> int:
    return v - (1 << 32) if v & 0x80000000 else v


class RoboClawMotor(DeviceLoop):
    def __init__(self, cfg: RoboClawConfig, clock: Clock, robot_id: str):
        super().__init__(f"motor controller {cfg.port}", 1.0 / cfg.poll_hz)
        self.cfg = cfg
        self.clock = clock
        self.robot_id = robot_id
        self.geometry = WheelGeometry(cfg.counts_per_rev, cfg.wheel_diameter_m, cfg.track_m)
        self.odometry = EncoderOdometry(self.geometry)
        self._lock = threading.Lock()
        self._cmd: VelocityCommand | None = None
        self._out: list[Odometry] = []
        self.battery_v: float | None = None
        self._failures = 0
        self._slow_at = -1e9
        self._ctl = None
        self.version = ""

    # -- what the agent's thread calls --
    def command(self, cmd: VelocityCommand) -> None:
        with self._lock:
            self._cmd = cmd

    def drain(self) -> list[Odometry]:
        with self._lock:
            out, self._out = self._out, []
        return out

    # -- the device thread --
    def open(self) -> None:
        from basicmicro import Basicmicro

        ctl = Basicmicro(self.cfg.port, self.cfg.baud, timeout=self.cfg.reply_timeout_s, retries=2)
        self._ctl = ctl
        if not ctl.Open():
            raise DeviceFault(f"cannot open {self.cfg.port}")
        ctl._port.timeout = self.cfg.reply_timeout_s      # a missing reply costs this, not the library's 1 s
        ok, version = ctl.ReadVersion(self.cfg.address)
        if not ok:
            raise DeviceFault(f"no RoboClaw answers at address {self.cfg.address:#x}")
        self.version = str(version).strip()
        if not ctl.SetTimeout(self.cfg.address, self.cfg.serial_timeout_s):
            raise DeviceFault("could not set the serial timeout")
        self.odometry.restart()
        self._failures = 0
        log.info("%s: %s at %#x, serial timeout %.1f s", self.fault.device, self.version, self.cfg.address,
                 self.cfg.serial_timeout_s)

    def close_device(self) -> None:
        if self._ctl is not None:
            self._ctl.close()
            self._ctl = None

    def on_stop(self) -> None:
        self._ctl.SpeedAccelM1M2(self.cfg.address, self._counts(self.cfg.brake_mps2), 0, 0)

    def _counts(self, mps: float) -> int:
        return int(round(mps * self.geometry.counts_per_m))

    def _exchange(self, fn, *args):
        """One library call; a failed one (bad CRC or no reply, after its retries) counts, and
        ``max_failures`` in a row are a fault.  Returns the call's result, None when it failed."""
        from basicmicro.exceptions import PacketTimeoutError

        try:
            result = fn(self.cfg.address, *args)
        except PacketTimeoutError:
            result = None
        ok = bool(result[0]) if isinstance(result, tuple) else bool(result)
        if ok:
            self._failures = 0
            return result
        self._failures += 1
        if self._failures >= self.cfg.max_failures:
            raise DeviceFault(f"no valid reply ({self._failures} exchanges in a row: bad CRC or silence)")
        return None

    def cycle(self) -> None:
        ctl = self._ctl
        if not ctl.is_connected:
            raise DeviceFault("the port closed")
        now = self.clock.now()
        with self._lock:
            cmd = self._cmd
        live = cmd is not None and now <= cmd.deadline_s and not self.fault.text
        v, w = (cmd.v_mps, cmd.omega_radps) if live else (0.0, 0.0)
        left, right = self.geometry.wheel_speeds(v, w)
        m1, m2 = (left, right) if self.cfg.m1_side == "left" else (right, left)
        accel = self.cfg.accel_mps2 if live and not cmd.brake else self.cfg.brake_mps2
        self._exchange(ctl.SpeedAccelM1M2, self._counts(accel), self.cfg.m1_sign * self._counts(m1),
                       self.cfg.m2_sign * self._counts(m2))
        enc = self._exchange(ctl.GetEncoders)
        if enc is not None:
            c1, c2 = self.cfg.m1_sign * _signed32(enc[1]), self.cfg.m2_sign * _signed32(enc[2])
            cl, cr = (c1, c2) if self.cfg.m1_side == "left" else (c2, c1)
            stamp = self.clock.now()
            if self.odometry.update(cl, cr, stamp):
                o = self.odometry
                with self._lock:
                    self._out.append(Odometry(stamp_s=stamp, robot_id=self.robot_id, x_m=o.x_m, y_m=o.y_m,
                                              yaw_rad=o.yaw_rad, v_mps=o.v_mps, omega_radps=o.omega_radps))
                    del self._out[:-200]       # an agent that stopped reading: keep the newest
        if now - self._slow_at >= SLOW_EVERY_S:
            self._slow_at = now
            batt = self._exchange(ctl.ReadMainBatteryVoltage)
            if batt is not None:
                self.battery_v = batt[1] / 10.0
            status = self._exchange(ctl.ReadError)
            if status is not None and (bits := status[1] & 0xFFFF):
                names = [name for bit, name in ERRORS.items() if bits & bit] or [f"error {bits:#06x}"]
                raise DeviceFault("controller error: " + ", ".join(names))
