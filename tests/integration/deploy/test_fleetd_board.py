"""`deploy/files/fleetd-board`, the machine's side of the deploy, on a directory tree of its own
(``FLEETD_BOARD_ROOT``): releases, roll-back and pruning."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

BOARD = Path(__file__).resolve().parents[3] / "deploy" / "files" / "fleetd-board"


def board(root: Path, *args: str) -> dict:
    run = subprocess.run([sys.executable, str(BOARD), *args], capture_output=True, text=True,
                         env={**os.environ, "FLEETD_BOARD_ROOT": str(root)})
    return json.loads(run.stdout)


def _release(root: Path, name: str, version: str) -> Path:
    rel = root / "releases" / name
    (root / "venvs" / version).mkdir(parents=True, exist_ok=True)
    rel.mkdir(parents=True)
    (rel / "venv").symlink_to(os.path.relpath(root / "venvs" / version, rel))
    (rel / "version").write_text(version + "\n")
    return rel


def _point(root: Path, link: str, rel: Path) -> None:
    (root / link).unlink(missing_ok=True)
    (root / link).symlink_to(os.path.relpath(rel, root))


def test_rollback_swaps_current_and_previous_and_a_discarded_release_is_gone(tmp_path):
    old, new = _release(tmp_path, "1-a", "1"), _release(tmp_path, "2-a", "2")
    _point(tmp_path, "current", new)
    _point(tmp_path, "previous", old)
    assert board(tmp_path, "current")["version"] == "2"
    out = board(tmp_path, "rollback")
    assert out == {"changed": True, "release": "1-a", "rolled_back_from": "2", "version": "1"}
    assert board(tmp_path, "rollback")["version"] == "2"        # and back again
    out = board(tmp_path, "rollback", "--discard")
    assert out["version"] == "1" and not new.exists() and not (tmp_path / "previous").is_symlink()
    assert board(tmp_path, "rollback") == {"changed": False, "version": "1", "msg": "no previous release to roll back to"}


def test_prune_keeps_what_a_rollback_needs_and_nothing_else(tmp_path):
    releases = [_release(tmp_path, f"{v}-a", v) for v in ("1", "2", "3", "4")]
    _point(tmp_path, "previous", releases[2])
    _point(tmp_path, "current", releases[3])
    for t, rel in enumerate(releases):
        os.utime(rel, (1000 + t, 1000 + t))
    house = tmp_path / "wheelhouse"
    for v in ("1", "2", "3", "4"):
        (house / f"x86_64-cp311-agent-{v}").mkdir(parents=True)
        (house / f"x86_64-cp311-agent-{v}.tar").write_bytes(b"")
    out = board(tmp_path, "prune", "2", "--wheelhouse", "x86_64-cp311-agent-4")
    assert out["changed"]
    assert sorted(p.name for p in (tmp_path / "releases").iterdir()) == ["3-a", "4-a"]
    assert sorted(p.name for p in (tmp_path / "venvs").iterdir()) == ["3", "4"]
    # the previous release's wheelhouse stays: after a roll-back, a deploy of it copies nothing
    assert sorted(p.name for p in house.iterdir()) == ["x86_64-cp311-agent-3", "x86_64-cp311-agent-3.tar",
                                                       "x86_64-cp311-agent-4", "x86_64-cp311-agent-4.tar"]
    assert board(tmp_path, "prune", "2", "--wheelhouse", "x86_64-cp311-agent-4") == {"changed": False, "removed": []}
