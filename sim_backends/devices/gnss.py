"""A GNSS receiver on a pty, speaking NMEA 0183, and the real gpsd reading it.

`NmeaReceiver` writes, for each fix the simulated GPS produces, the sentences a plain
receiver sends: GST (the receiver's error estimate: 1-sigma latitude and longitude errors,
m), GGA (fix, satellites, HDOP) and RMC (speed, course, date), each with its XOR checksum.  `start_gpsd` runs the real gpsd on that pty (``gpsd -N -n -b -S PORT``), as on a
robot board; the ``parts`` driver then reads gpsd's JSON, exactly as on the board.
"""
from __future__ import annotations

import math
import shutil
import subprocess
from datetime import datetime, timedelta, timezone
from pathlib import Path

from agents.geometry.geodesy import LocalFrame, enu_yaw_to_heading
from sim_backends.devices.pty_port import PtyPort

EPOCH = datetime(2026, 6, 1, tzinfo=timezone.utc)     # simulated time 0 as UTC, for the sentences


def checksum(body: str) -> str:
    x = 0
    for ch in body:
        x ^= ord(ch)
    return f"{x:02X}"


def sentence(body: str) -> str:
    return f"${body}*{checksum(body)}\r\n"


def _lat(lat: float) -> tuple[str, str]:
    d = abs(lat)
    return f"{int(d):02d}{(d - int(d)) * 60:010.7f}", "N" if lat >= 0 else "S"


def _lon(lon: float) -> tuple[str, str]:
    d = abs(lon)
    return f"{int(d):03d}{(d - int(d)) * 60:010.7f}", "E" if lon >= 0 else "W"


def nmea_fix(t_s: float, lat: float, lon: float, alt_m: float, std_m: float, speed_mps: float, yaw_rad: float,
             satellites: int = 10) -> str:
    """GST + GGA + RMC for a fix at simulated time ``t_s`` (a 3D GPS fix, quality 1); the error
    estimate first, so that gpsd has it for the fix of the same second."""
    when = EPOCH + timedelta(seconds=t_s)
    hms = when.strftime("%H%M%S") + f".{when.microsecond // 10000:02d}"
    la, ns = _lat(lat)
    lo, ew = _lon(lon)
    hdop = max(std_m / 2.5, 0.5)
    course = math.degrees(enu_yaw_to_heading(yaw_rad))
    gga = f"GPGGA,{hms},{la},{ns},{lo},{ew},1,{satellites:02d},{hdop:.1f},{alt_m:.1f},M,0.0,M,,"
    rmc = f"GPRMC,{hms},A,{la},{ns},{lo},{ew},{speed_mps / 0.514444:.2f},{course:.1f},{when.strftime('%d%m%y')},,,A"
    gst = f"GPGST,{hms},{std_m:.2f},{std_m:.2f},{std_m:.2f},0.0,{std_m:.2f},{std_m:.2f},{1.5 * std_m:.2f}"
    return sentence(gst) + sentence(gga) + sentence(rmc)


class NmeaReceiver:
    """The simulated GPS of one robot, as NMEA on a pty (its ``port.link`` is the device path)."""

    def __init__(self, port: PtyPort, frame: LocalFrame):
        self.port = port
        self.frame = frame
        self.sent = 0

    def on_fix(self, t_s: float, x_m: float, y_m: float, std_m: float, speed_mps: float = 0.0,
               yaw_rad: float = 0.0) -> None:
        lat, lon, alt = self.frame.to_geodetic(x_m, y_m, 0.0)
        self.port.write(nmea_fix(t_s, lat, lon, alt, std_m, speed_mps, yaw_rad).encode())
        self.sent += 1

    def close(self) -> None:
        self.port.close()


def gpsd_binary() -> str | None:
    """gpsd's path (Debian's gpsd package), or None when it is not installed."""
    return shutil.which("gpsd") or next((p for p in ("/usr/sbin/gpsd", "/sbin/gpsd") if Path(p).exists()), None)


def start_gpsd(device: str | Path, port: int, control_socket: str | Path, log_path: str | Path | None = None
               ) -> subprocess.Popen:
    """The real gpsd on ``device``, answering on 127.0.0.1:``port``; read-only (``-b``: it never
    writes to the receiver), in the foreground (``-N``), polling without a client (``-n``)."""
    binary = gpsd_binary()
    if binary is None:
        raise FileNotFoundError("gpsd is not installed (Debian: apt-get install gpsd)")
    out = open(log_path, "ab") if log_path else subprocess.DEVNULL
    try:
        return subprocess.Popen([binary, "-N", "-n", "-b", "-S", str(port), "-F", str(control_socket), str(device)],
                                stdout=out, stderr=subprocess.STDOUT)
    finally:
        if log_path:
            out.close()
