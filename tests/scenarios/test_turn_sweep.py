"""Issue 13 part 10, closed loop: the turn sweep's missions (experiments/turn_sweep.py) with the
robots' dynamics, the agents' control laws and the station.  Two trials, run as the experiment
runs them: a wedge of ten turned back by 156 degrees, then 100 and 67 (13 collisions before the
station re-formed at sharp turns and waited for every follower at its slot), and the same group
with re-forming at turns off, which the suite keeps as the reason for it."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def sweep(*station_set: str) -> dict:
    args = [sys.executable, str(ROOT / "experiments/turn_sweep.py"), "--trials", "1", "--seed", "100", "--jobs", "1"]
    for item in station_set:
        args += ["--station-set", item]
    out = subprocess.run(args, capture_output=True, text=True, timeout=900)
    assert out.returncode in (0, 1), out.stderr
    return json.loads(out.stdout)


@pytest.mark.timeout(1000)
def test_a_group_of_ten_turned_back_keeps_formation_without_a_collision():
    rep = sweep()
    trial = rep["trials"][0]
    assert trial["robots"] == 10 and max(abs(a) for a in trial["turns_deg"]) > 150
    assert trial["success"] and trial["collisions"] == 0 and trial["goals"] == "4/4", trial
    assert trial["min_robot_clearance_m"] > 0.05 and rep["summary"]["succeeded"] == 1


@pytest.mark.timeout(1000)
def test_kept_rigid_through_the_same_turns_the_group_collides():
    trial = sweep("mission.reform_turn_deg=180")["trials"][0]
    assert trial["collisions"] > 0 and not trial["success"], trial
