"""`GpsdReceiver`: GNSS fixes from gpsd (the standard daemon on a Pi), as the wire's `GpsFix`.

gpsd's JSON protocol is read with the ``gpsdclient`` package (``?WATCH`` with JSON on; each
TPV report is a fix).  A TPV is used when its mode is at least ``min_mode`` (2D or 3D);
its position converts to the fleet's local ENU frame through the fleet's origin, and the
receiver's own error estimate becomes the fusion's 1-sigma: the receiver's GST report
(1-sigma latitude and longitude errors, m) when one came within ``GST_FRESH_S``, else
gpsd's ``epx``/``epy`` (95 % confidence) divided by ``confidence_sigmas``, else ``eph``
likewise, else ``fallback_std_m``; a 2D fix's variance is inflated by ``mode2_inflation``.  Faults: gpsd unreachable or gone, and no
report at all for ``SILENT_S`` (the receiver unplugged).  No fix is not a fault: the robot
carries on with its odometry and the station's fixes.
"""
from __future__ import annotations

import math
import threading

from agents.config.drivers import GeoOrigin, GpsdConfig
from agents.drivers.device_loop import DeviceFault, DeviceLoop
from agents.geometry.geodesy import LocalFrame
from agents.runtime.clock import Clock
from agents.wire.messages import GpsFix

SILENT_S = 3.0
GST_FRESH_S = 2.0


def fix_std_m(tpv: dict, cfg: GpsdConfig, gst: dict | None = None) -> float:
    """The 1-sigma horizontal error (m) the fusion gets for a TPV report (and the receiver's
    latest GST report, if fresh)."""
    epx, epy, eph = tpv.get("epx"), tpv.get("epy"), tpv.get("eph")
    if gst is not None and gst.get("lat") is not None and gst.get("lon") is not None:
        std = math.sqrt(0.5 * (gst["lat"] ** 2 + gst["lon"] ** 2))
    elif epx is not None and epy is not None:
        std = math.sqrt(0.5 * (epx * epx + epy * epy)) / cfg.confidence_sigmas
    elif eph is not None:
        std = eph / cfg.confidence_sigmas
    else:
        std = cfg.fallback_std_m
    if tpv.get("mode") == 2:
        std *= math.sqrt(cfg.mode2_inflation)
    return max(std, cfg.min_std_m)


class GpsdReceiver(DeviceLoop):
    def __init__(self, cfg: GpsdConfig, origin: GeoOrigin, clock: Clock, robot_id: str):
        super().__init__(f"gps (gpsd {cfg.host}:{cfg.port})", 0.0)
        self.cfg = cfg
        self.frame = LocalFrame(origin.lat_deg, origin.lon_deg, origin.alt_m)
        self.clock = clock
        self.robot_id = robot_id
        self._lock = threading.Lock()
        self._out: list[GpsFix] = []
        self._client = None
        self._reports = None
        self.last_tpv: dict | None = None      # the latest TPV report as gpsd sent it
        self._gst: tuple[dict, float] | None = None    # the latest GST report, and when
        self.no_fix = 0                        # TPVs below min_mode

    def drain(self) -> list[GpsFix]:
        with self._lock:
            out, self._out = self._out, []
        return out

    def open(self) -> None:
        from gpsdclient import GPSDClient

        self._client = GPSDClient(self.cfg.host, self.cfg.port, timeout=SILENT_S)
        try:
            self._reports = iter(self._client.dict_stream(convert_datetime=False, filter=["TPV", "GST"]))
            self._next()                     # connects; the first TPV (or the silence) tells
        except (OSError, EnvironmentError) as exc:
            raise DeviceFault(f"gpsd not reachable ({exc})") from exc

    def _next(self) -> None:
        try:
            tpv = next(self._reports)
        except StopIteration:
            raise DeviceFault("gpsd closed the connection") from None
        except TimeoutError:
            raise DeviceFault(f"no report from gpsd for {SILENT_S:.0f} s (receiver unplugged?)") from None
        self._on_tpv(tpv)

    def cycle(self) -> None:
        self._next()

    def close_device(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def _fresh_gst(self) -> dict | None:
        if self._gst is None or self.clock.now() - self._gst[1] > GST_FRESH_S:
            return None
        return self._gst[0]

    def _on_tpv(self, tpv: dict) -> None:
        if self.cfg.device is not None and tpv.get("device") != self.cfg.device:
            return
        if tpv.get("class") == "GST":
            self._gst = (tpv, self.clock.now())
            return
        self.last_tpv = tpv
        mode, lat, lon = tpv.get("mode", 0), tpv.get("lat"), tpv.get("lon")
        if mode < self.cfg.min_mode or lat is None or lon is None:
            self.no_fix += 1
            return
        alt = tpv.get("altHAE", tpv.get("alt"))
        x, y, _ = self.frame.to_local(lat, lon, self.frame.alt_m if alt is None else alt)
        fix = GpsFix(stamp_s=self.clock.now(), robot_id=self.robot_id, x_m=x, y_m=y, std_m=fix_std_m(tpv, self.cfg, self._fresh_gst()))
        with self._lock:
            self._out.append(fix)
            del self._out[:-50]
