"""WGS84 geodetic coordinates <-> the fleet's local ENU frame.  The one place these live.

The whole system works in a local East-North-Up frame (metres) whose origin is a
geodetic point configured per world (`LocalFrame`).  GPS fixes, MAVLink positions and
drone telemetry are converted here, exactly (through ECEF), not by a flat-earth
approximation, so the frame stays right over a site of tens of kilometres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

WGS84_A = 6378137.0                     # semi-major axis, m
WGS84_F = 1.0 / 298.257223563           # flattening
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)    # first eccentricity squared
WGS84_B = WGS84_A * (1.0 - WGS84_F)


def geodetic_to_ecef(lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    s, c = math.sin(lat), math.cos(lat)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
    return ((n + alt_m) * c * math.cos(lon), (n + alt_m) * c * math.sin(lon), (n * (1.0 - WGS84_E2) + alt_m) * s)


def ecef_to_geodetic(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Latitude, longitude (degrees) and ellipsoidal height (m); iterated to below 1e-12 rad."""
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - WGS84_E2))
    for _ in range(10):
        s = math.sin(lat)
        n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
        alt = p / math.cos(lat) - n if abs(lat) < math.pi / 4 else z / s - n * (1.0 - WGS84_E2)
        new = math.atan2(z, p * (1.0 - WGS84_E2 * n / (n + alt)))
        if abs(new - lat) < 1e-12:
            lat = new
            break
        lat = new
    s = math.sin(lat)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
    alt = p / math.cos(lat) - n if abs(lat) < math.pi / 4 else z / s - n * (1.0 - WGS84_E2)
    return math.degrees(lat), math.degrees(lon), alt


@dataclass(frozen=True)
class LocalFrame:
    """A local ENU frame: x east, y north, z up (metres), origin at a geodetic point."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        if not (-90.0 < self.lat_deg < 90.0 and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"origin ({self.lat_deg}, {self.lon_deg}) is not a valid latitude/longitude")

    def _rotation(self) -> tuple[float, float, float, float]:
        lat, lon = math.radians(self.lat_deg), math.radians(self.lon_deg)
        return math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)

    def to_local(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        x, y, z = geodetic_to_ecef(lat_deg, lon_deg, alt_m)
        x0, y0, z0 = geodetic_to_ecef(self.lat_deg, self.lon_deg, self.alt_m)
        dx, dy, dz = x - x0, y - y0, z - z0
        sl, cl, so, co = self._rotation()
        east = -so * dx + co * dy
        north = -sl * co * dx - sl * so * dy + cl * dz
        up = cl * co * dx + cl * so * dy + sl * dz
        return east, north, up

    def to_geodetic(self, east: float, north: float, up: float) -> tuple[float, float, float]:
        sl, cl, so, co = self._rotation()
        dx = -so * east - sl * co * north + cl * co * up
        dy = co * east - sl * so * north + cl * so * up
        dz = cl * north + sl * up
        x0, y0, z0 = geodetic_to_ecef(self.lat_deg, self.lon_deg, self.alt_m)
        return ecef_to_geodetic(x0 + dx, y0 + dy, z0 + dz)


def enu_yaw_to_heading(yaw_rad: float) -> float:
    """ENU yaw (counter-clockwise from east) -> compass heading (clockwise from north), radians in [0, 2pi)."""
    return (math.pi / 2 - yaw_rad) % (2 * math.pi)


def heading_to_enu_yaw(heading_rad: float) -> float:
    """Compass heading (clockwise from north) -> ENU yaw in [-pi, pi)."""
    return (math.pi / 2 - heading_rad + math.pi) % (2 * math.pi) - math.pi
