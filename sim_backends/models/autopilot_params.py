"""The simulated vehicle's parameters: a small documented set with ArduCopter's names and units.

Each has a default, an allowed range and a meaning; `ParamSet.set` refuses values out of
range (the MAVLink face then echoes the unchanged value, as ArduPilot does).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ParamDef:
    default: float
    lo: float
    hi: float
    doc: str
    choices: tuple[float, ...] = ()


PARAMS: dict[str, ParamDef] = {
    "FS_GCS_ENABLE": ParamDef(0, 0, 100, "GCS failsafe action: 0 off (ArduCopter's default), 1 RTL, 5 LAND, "
                                         "100 LOITER (simulator extension)", (0, 1, 5, 100)),
    "FS_GCS_TIMEOUT": ParamDef(5, 2, 120, "seconds without a GCS heartbeat before the GCS failsafe"),
    "BATT_LOW_MAH": ParamDef(1000, 0, 100000, "remaining capacity (mAh) that triggers the low-battery failsafe; 0 off"),
    "BATT_FS_LOW_ACT": ParamDef(2, 0, 2, "low-battery action: 0 none, 1 LAND, 2 RTL", (0, 1, 2)),
    "WPNAV_SPEED": ParamDef(500, 20, 2000, "horizontal speed in AUTO / GUIDED / RTL, cm/s"),
    "WPNAV_SPEED_UP": ParamDef(250, 10, 1000, "climb speed, cm/s"),
    "WPNAV_SPEED_DN": ParamDef(150, 10, 500, "descent speed, cm/s"),
    "LAND_SPEED": ParamDef(50, 30, 200, "final descent speed when landing, cm/s"),
    "RTL_ALT": ParamDef(1500, 200, 30000, "minimum altitude for the return leg of RTL, cm"),
    "DISARM_DELAY": ParamDef(10, 0, 127, "seconds landed and armed before the motors disarm by themselves; 0 never"),
}


class ParamSet:
    def __init__(self) -> None:
        self.values = {name: d.default for name, d in PARAMS.items()}

    @property
    def names(self) -> list[str]:
        return list(PARAMS)

    def get(self, name: str) -> float:
        return self.values[name]

    def set(self, name: str, value: float) -> str | None:
        """Set a parameter; returns None, or why the value was refused."""
        d = PARAMS.get(name)
        if d is None:
            return f"unknown parameter {name}"
        if not (d.lo <= value <= d.hi) or (d.choices and value not in d.choices):
            allowed = ", ".join(f"{c:g}" for c in d.choices) if d.choices else f"{d.lo:g}..{d.hi:g}"
            return f"{name}={value:g} refused: allowed {allowed}"
        self.values[name] = float(value)
        return None
