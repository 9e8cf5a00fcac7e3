"""`MissionStore` on a real SQLite file: what is saved comes back, tiles are written only when they
changed, and a save that fails half-way leaves the previous state whole."""
import sqlite3

import pytest

from fleetd.runtime.mission_store import MissionStore


def test_mission_and_map_come_back_from_a_new_store(tmp_path):
    store = MissionStore(tmp_path, "station")
    assert store.load() is None and store.load_map() is None
    store.save({"goals": [[1.0, 2.0]]}, 3.0)
    store.save_map({"version": 1}, {(0, 0): b"a", (1, -1): b"b"})
    store.save_map({"version": 2}, {(1, -1): b"c"})        # only the changed tile
    store.close()
    again = MissionStore(tmp_path, "station")
    assert again.load() == {"goals": [[1.0, 2.0]]}
    assert again.load_map() == ({"version": 2}, {(0, 0): b"a", (1, -1): b"c"})
    assert MissionStore(tmp_path, "another station").load_map() is None
    again.forget_map()
    assert again.load_map() is None and again.load() == {"goals": [[1.0, 2.0]]}


def test_a_save_that_fails_half_way_leaves_the_previous_map(tmp_path):
    store = MissionStore(tmp_path, "station")
    store.save_map({"version": 1}, {(0, 0): b"a"})
    with pytest.raises(TypeError):       # the state does not serialise, after the tiles were written
        store.save_map({"version": object()}, {(0, 0): b"new", (5, 5): b"more"})
    assert store.load_map() == ({"version": 1}, {(0, 0): b"a"})
    store.save_map({"version": 3}, {(5, 5): b"more"})    # and the store still works
    assert store.load_map() == ({"version": 3}, {(0, 0): b"a", (5, 5): b"more"})


def test_an_unreadable_row_reads_as_nothing_kept(tmp_path):
    store = MissionStore(tmp_path, "station")
    store.close()
    db = sqlite3.connect(tmp_path / "mission.sqlite")
    db.execute("INSERT INTO mission VALUES ('station', 0.0, 'not json')")
    db.execute("INSERT INTO map_state VALUES ('station', '[1, 2]')")
    db.commit()
    db.close()
    store = MissionStore(tmp_path, "station")
    assert store.load() is None and store.load_map() is None
