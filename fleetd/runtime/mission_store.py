"""`MissionStore`: the station's mission and its drone map kept in ``<data_dir>/mission.sqlite``
so that a restarted fleetd carries on (issue 13 part 6).

Three tables, keyed by station id:

* ``mission``: the `Station.snapshot` as JSON (goals, progress, the coordinator's state, the
  formation, the drone map's obstacles, the lidar's local map), one row replaced at a time;
* ``map_state``: the `MapBuilder.state` as JSON (georeference, tie, counts);
* ``mosaic_tile``: the mosaic's tiles as 8-bit PNGs, only those blended into since the last save
  are written.

Every save is one SQLite transaction: a crash mid-write leaves the previous state whole.  One
connection serves the station's thread and the map's thread, so calls are serialised here.
"""
from __future__ import annotations

import json
import sqlite3
import threading
from contextlib import contextmanager
from pathlib import Path

FILE = "mission.sqlite"


class MissionStore:
    def __init__(self, data_dir: str | Path, station_id: str):
        self.path = Path(data_dir) / FILE
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.station_id = station_id
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("CREATE TABLE IF NOT EXISTS mission (station TEXT PRIMARY KEY, stamp_s REAL, state TEXT)")
        self._db.execute("CREATE TABLE IF NOT EXISTS map_state (station TEXT PRIMARY KEY, state TEXT)")
        self._db.execute("CREATE TABLE IF NOT EXISTS mosaic_tile "
                         "(station TEXT, tu INTEGER, tv INTEGER, png BLOB, PRIMARY KEY (station, tu, tv))")

    @contextmanager
    def _transaction(self):
        """One explicit transaction (the connection is in autocommit mode, so it needs its BEGIN)."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    # -- the mission ---------------------------------------------------------------------
    def load(self) -> dict | None:
        with self._lock:
            row = self._db.execute("SELECT state FROM mission WHERE station = ?", (self.station_id,)).fetchone()
        return None if row is None else _json_dict(row[0])

    def save(self, snap: dict, stamp_s: float) -> None:
        with self._transaction():
            self._db.execute("INSERT OR REPLACE INTO mission (station, stamp_s, state) VALUES (?, ?, ?)",
                             (self.station_id, stamp_s, json.dumps(snap)))

    # -- the drone's map -----------------------------------------------------------------
    def load_map(self) -> tuple[dict, dict[tuple[int, int], bytes]] | None:
        """The kept map state and every kept tile by (tu, tv), or None when no map was kept."""
        with self._lock:
            row = self._db.execute("SELECT state FROM map_state WHERE station = ?", (self.station_id,)).fetchone()
            if row is None or (state := _json_dict(row[0])) is None:
                return None
            tiles = {(tu, tv): bytes(png) for tu, tv, png in
                     self._db.execute("SELECT tu, tv, png FROM mosaic_tile WHERE station = ?", (self.station_id,))}
        return state, tiles

    def save_map(self, state: dict, changed_tiles: dict[tuple[int, int], bytes]) -> None:
        """The map state and the tiles changed since the last save, in one transaction."""
        with self._transaction():
            self._db.executemany("INSERT OR REPLACE INTO mosaic_tile (station, tu, tv, png) VALUES (?, ?, ?, ?)",
                                 [(self.station_id, tu, tv, png) for (tu, tv), png in changed_tiles.items()])
            self._db.execute("INSERT OR REPLACE INTO map_state (station, state) VALUES (?, ?)",
                             (self.station_id, json.dumps(state)))

    def forget_map(self) -> None:
        """Drop the kept map (it could not be restored: another grid, or unreadable)."""
        with self._transaction():
            self._db.execute("DELETE FROM mosaic_tile WHERE station = ?", (self.station_id,))
            self._db.execute("DELETE FROM map_state WHERE station = ?", (self.station_id,))

    def close(self) -> None:
        with self._lock:
            self._db.close()


def _json_dict(text: str) -> dict | None:
    try:
        value = json.loads(text)
    except ValueError:
        return None
    return value if isinstance(value, dict) else None
