"""`StreamWatch`: the telemetry fleetd asked the vehicle for, and whether it arrives (pure).

ArduCopter sends only its heartbeat until a ground station asks (MAVn_* stream parameters
are unset on a fresh vehicle, and read only at boot), so fleetd asks on every connect with
MAV_CMD_SET_MESSAGE_INTERVAL.  A stream the vehicle accepted but that does not arrive
within ``grace_s`` (or three of its periods, whichever is longer), or stops for that long,
is "missing"; the link asks once more, then reports it.  Times are station seconds.
"""
from __future__ import annotations

from collections import deque

from fleetd.drone import StreamStatus
from fleetd.drone.mavlink_io import mav

# What fleetd needs (Hz, in the vehicle's time): position and attitude for the escort and
# for posing frames, battery and pre-arm state, GPS fix, landed state, mission progress,
# the EKF's health.  HOME_POSITION is asked for once per connect and after each arming.
DEFAULT_STREAMS = {"GLOBAL_POSITION_INT": 10.0, "ATTITUDE": 10.0, "SYS_STATUS": 2.0, "GPS_RAW_INT": 2.0,
                   "EXTENDED_SYS_STATE": 2.0, "MISSION_CURRENT": 1.0, "EKF_STATUS_REPORT": 1.0}
OPTIONAL = ("EKF_STATUS_REPORT",)   # ArduPilot's; another autopilot may refuse it


def message_id(name: str) -> int:
    """The MAVLink message id of a message name (ValueError naming the known ones)."""
    mid = getattr(mav, f"MAVLINK_MSG_ID_{name}", None)
    if mid is None:
        raise ValueError(f"unknown MAVLink message {name!r}; e.g. {', '.join(DEFAULT_STREAMS)}")
    return mid


class StreamWatch:
    def __init__(self, wanted: dict[str, float], grace_s: float = 3.0):
        self.wanted = dict(wanted)
        self.grace_s = grace_s
        self._state: dict[str, str] = {}
        self._asked_at: dict[str, float] = {}
        self._arrivals: dict[str, deque] = {name: deque(maxlen=20) for name in wanted}
        self._reasked: set[str] = set()

    def restart(self) -> None:
        """A new connection (or a rebooted vehicle): everything must be asked for again."""
        self._state.clear()
        self._asked_at.clear()
        self._reasked.clear()
        for q in self._arrivals.values():
            q.clear()

    def asked(self, name: str, result: str, now: float) -> None:
        """The vehicle's answer to our request: "accepted", "refused", "unsupported" or "no_answer"."""
        self._asked_at[name] = now
        self._state[name] = "requested" if result == "accepted" else result

    def seen(self, name: str, now: float) -> None:
        q = self._arrivals.get(name)
        if q is not None:
            q.append(now)
            if self._state.get(name) in ("requested", "missing", "no_answer"):
                self._state[name] = "ok"

    def _limit(self, name: str) -> float:
        return max(self.grace_s, 3.0 / self.wanted[name])

    def check(self, now: float) -> tuple[list[str], list[str]]:
        """(streams to ask for once more, streams now reported missing)."""
        again, missing = [], []
        for name in self.wanted:
            state = self._state.get(name)
            if state not in ("requested", "ok", "no_answer"):
                continue
            q = self._arrivals[name]
            since = q[-1] if q and q[-1] >= self._asked_at[name] else self._asked_at[name]
            if now - since <= self._limit(name):
                continue
            if name not in self._reasked:
                self._reasked.add(name)
                self._asked_at[name] = now
                again.append(name)
            else:
                self._state[name] = "missing"
                missing.append(name)
        return again, missing

    def status(self, now: float) -> list[StreamStatus]:
        out = []
        for name, hz in self.wanted.items():
            q = self._arrivals[name]
            rate = (len(q) - 1) / (q[-1] - q[0]) if len(q) >= 3 and q[-1] > q[0] else None
            out.append(StreamStatus(name, hz, self._state.get(name, "not_asked"),
                                    round(rate, 2) if rate is not None else None,
                                    round(now - q[-1], 3) if q else None))
        return out
