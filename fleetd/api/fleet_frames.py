"""`FleetFrames`: the ``GET /fleet`` body as JSON text, built once per station step and shared by
every request and every stream reader.

Built under the runtime's lock (the views read live state), serialised outside it; a reader
that asks again within the same step gets the same text.  Under 50 stream readers the station
pays for one body a step, not one per reader.
"""
from __future__ import annotations

import threading

from fleetd.api.views import fleet_view
from fleetd.runtime.station_runtime import StationRuntime


class FleetFrames:
    def __init__(self, rt: StationRuntime):
        self.rt = rt
        self._lock = threading.Lock()
        self._tick: tuple[int, int] | None = None
        self._json = ""
        self.built = 0            # bodies built (one per step at most, however many readers)

    def json(self) -> str:
        with self._lock:
            # a new step, or news between steps (an event: a collision, an operator's command)
            tick = (self.rt.ticks, self.rt.station.events.last_seq)
            if tick != self._tick or not self._json:
                with self.rt.lock:
                    view = fleet_view(self.rt)
                self._json, self._tick = view.model_dump_json(), tick
                self.built += 1
            return self._json

    def frame(self, events_json: list[str]) -> str:
        """A stream frame: the body with the ``events`` (each already JSON) added."""
        body = self.json()
        return body[:-1] + ',"events":[' + ",".join(events_json) + "]}"
