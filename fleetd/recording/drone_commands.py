"""A `DroneLink` whose commands are recorded as they go: the command, its arguments, and the
link's refusal if it raised one.  Everything else passes straight through."""
from __future__ import annotations

from typing import Callable

COMMANDS = frozenset({"arm", "disarm", "mission_start", "set_home", "takeoff", "goto", "land", "rtl", "set_mode",
                      "upload_mission"})


class RecordedDroneLink:
    def __init__(self, link, record: Callable[[str, tuple, str | None], None]):
        self._link = link
        self._record = record

    def __getattr__(self, name: str):
        attr = getattr(self._link, name)
        if name not in COMMANDS:
            return attr

        def command(*args, **kwargs):
            try:
                result = attr(*args, **kwargs)
            except Exception as exc:
                self._record(name, args + tuple(kwargs.values()), str(exc) or type(exc).__name__)
                raise
            self._record(name, args + tuple(kwargs.values()), None)
            return result

        return command
