"""`MissionStore`: the station's mission kept in ``<data_dir>/mission.sqlite`` so that a
restarted fleetd carries on (issue 13 part 6).

One row per station id: the `Station.snapshot` as JSON, replaced in one SQLite transaction
(a crash mid-write leaves the previous row).  Written when the station's event log has moved
on, at most once a second.
"""
from __future__ import annotations

import json
import sqlite3
from pathlib import Path

FILE = "mission.sqlite"


class MissionStore:
    def __init__(self, data_dir: str | Path, station_id: str):
        self.path = Path(data_dir) / FILE
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.station_id = station_id
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("CREATE TABLE IF NOT EXISTS mission (station TEXT PRIMARY KEY, stamp_s REAL, state TEXT)")

    def load(self) -> dict | None:
        row = self._db.execute("SELECT state FROM mission WHERE station = ?", (self.station_id,)).fetchone()
        if row is None:
            return None
        try:
            snap = json.loads(row[0])
        except ValueError:
            return None
        return snap if isinstance(snap, dict) else None

    def save(self, snap: dict, stamp_s: float) -> None:
        with self._db:      # one transaction
            self._db.execute("INSERT OR REPLACE INTO mission (station, stamp_s, state) VALUES (?, ?, ?)",
                             (self.station_id, stamp_s, json.dumps(snap)))

    def close(self) -> None:
        self._db.close()
