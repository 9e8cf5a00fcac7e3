"""``fleetd slam run`` as a user runs it: on a log it has never seen (a synthetic CARMEN log of
another world, written to a file), with bad flags, and on the two real logs of ../shared/data
with the accuracy targets of issue 12 (accuracy only, never timing)."""
import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from tests.unit.fleetd.slam import ring_world

pytestmark = pytest.mark.e2e
PY = sys.executable


def run_slam(log, out_dir, *flags, timeout=600):
    return subprocess.run([PY, "-m", "fleetd.cli.main", "slam", "run", str(log), "--out", str(out_dir), *flags],
                          capture_output=True, text=True, timeout=timeout)


def test_slam_run_on_a_new_log_writes_trajectory_map_and_scores(tmp_path):
    log = tmp_path / "ring.log"
    log.write_text(ring_world.carmen_log(ring_world.drive(), np.random.default_rng(9)))
    out = run_slam(log, tmp_path / "out", "--seed", "4")
    assert out.returncode == 0, out.stderr
    assert "slam" in out.stderr and "217/217" in out.stderr           # the progress bar
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["scans"] == 217 and report["seed"] == 4 and report["loops_accepted"] > 0
    assert report["scores"]["odometry"]["ate_rmse_m"] > 1.0
    assert report["scores"]["slam"]["ate_rmse_m"] < 0.1
    lines = (tmp_path / "out" / "trajectory.tum").read_text().splitlines()
    assert len(lines) == 217 and lines[0].split()[0] == "100.000000" and len(lines[0].split()) == 8
    meta = dict(line.split(": ", 1) for line in (tmp_path / "out" / "map.yaml").read_text().splitlines())
    assert meta["image"] == "map.png" and float(meta["resolution"]) == 0.05
    img = cv2.imread(str(tmp_path / "out" / "map.png"), cv2.IMREAD_GRAYSCALE)
    assert set(np.unique(img)) == {0, 205, 254}
    # the ring's outer wall is 24 m long: the occupied pixels span about that much
    cols = np.nonzero((img == 0).any(axis=0))[0]
    assert 23.5 < (cols.max() - cols.min() + 1) * 0.05 < 24.6


def test_slam_run_refuses_bad_input(tmp_path):
    out = run_slam(tmp_path / "missing.log", tmp_path / "out")
    assert out.returncode == 2 and "missing.log" in out.stderr
    (tmp_path / "empty.log").write_text("# nothing\nODOM 0 0 0 0 0 0 1 h 1\n")
    out = run_slam(tmp_path / "empty.log", tmp_path / "out")
    assert out.returncode == 2 and "no FLASER lines" in out.stderr
    out = run_slam(tmp_path / "empty.log", tmp_path / "out", "--noise", "drift=2")
    assert out.returncode == 2 and "unknown key 'drift'" in out.stderr and "translation" in out.stderr
    out = run_slam(tmp_path / "empty.log", tmp_path / "out", "--noise", "heading=-1")
    assert out.returncode == 2 and "heading must be >= 0" in out.stderr


@pytest.mark.parametrize("name,ate_max", [("intel", 0.3), ("aces", 0.5)])
def test_slam_meets_the_accuracy_targets_on_real_logs(shared_data, tmp_path, name, ate_max):
    log = shared_data / "lidar" / f"{name}-corrected.log.gz"
    out = run_slam(log, tmp_path, "--no-progress", timeout=900)
    assert out.returncode == 0, out.stderr
    scores = json.loads((tmp_path / "report.json").read_text())["scores"]
    slam, odometry = scores["slam"], scores["odometry"]
    assert odometry["ate_rmse_m"] > 2.5                   # the default noise model is a strong one
    assert slam["rpe10_m"] <= 0.06 and slam["rpe10_deg"] <= 1.0
    assert slam["rpe1_m"] < odometry["rpe1_m"] and slam["rpe1_deg"] < odometry["rpe1_deg"]
    assert slam["ate_rmse_m"] <= ate_max
