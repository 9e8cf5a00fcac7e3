"""``fleet-sim survey-frames`` and ``fleetd map build`` as a user runs them, on rendered and on real frames."""
import csv
import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from tests.conftest import raster_polygons

pytestmark = pytest.mark.e2e
PY = sys.executable


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    frames = tmp_path_factory.mktemp("survey")
    out = subprocess.run([PY, "-m", "sim_backends.cli.main", "survey-frames", "--out", str(frames), "--alt", "30",
                          "--pose-noise-m", "0.3", "--yaw-noise-deg", "0.5"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return frames


def test_map_build_writes_the_map_and_a_report(survey, tmp_path):
    out_dir = tmp_path / "map"
    out = subprocess.run([PY, "-m", "fleetd.cli.main", "map", "build", str(survey), "--out", str(out_dir), "--fx-px", "1000",
                          "--pose-std-m", "0.3", "--yaw-std-deg", "0.5"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "map build" in out.stderr and "25/25" in out.stderr   # the progress bar
    report = json.loads((out_dir / "report.json").read_text())
    assert report["frames"] == 25 and report["placed"] == 25 and report["rejected"] == 0
    assert report["registered"] >= 24 and report["timings"]["frame_ms_mean"] > 0
    assert "frames: 25; placed 25" in (out_dir / "report.md").read_text()
    meta = json.loads((out_dir / "map.json").read_text())
    mosaic = cv2.imread(str(out_dir / "mosaic.png"), cv2.IMREAD_UNCHANGED)
    assert mosaic.shape == (meta["mosaic"]["height_px"], meta["mosaic"]["width_px"], 4)
    occ = cv2.imread(str(out_dir / "occupancy.png"), cv2.IMREAD_UNCHANGED)
    assert occ.shape == (meta["occupancy"]["height"], meta["occupancy"]["width"])
    # Obstacles against the truth the renderer wrote beside the frames.  The telemetry here is noisy
    # (0.3 m, 0.5°), which leaves the whole map about 0.2 m off: IoU about 0.8 on these small rocks
    # (>= 0.9 with the simulator's own telemetry: tests/unit/fleetd/test_map_builder.py).
    truth = json.loads((survey / "truth.json").read_text())
    found = [raster_polygons([o["polygon_m"]]) for o in json.loads((out_dir / "obstacles.json").read_text())["obstacles"]]
    assert len(found) == len(truth["obstacles"])
    for ob in truth["obstacles"]:
        t = raster_polygons([ob["polygon_m"]])
        assert max((t & d).sum() / (t | d).sum() for d in found) >= 0.7, ob["name"]


def test_map_build_refuses_bad_input_with_a_clear_message(tmp_path, survey):
    out = subprocess.run([PY, "-m", "fleetd.cli.main", "map", "build", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "not a directory" in out.stderr
    bad = tmp_path / "bad"
    shutil.copytree(survey, bad)
    rows = list(csv.reader((bad / "poses.csv").open()))
    rows[3][2] = "north"
    with (bad / "poses.csv").open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    out = subprocess.run([PY, "-m", "fleetd.cli.main", "map", "build", str(bad), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "poses.csv:4" in out.stderr and "must be a number" in out.stderr


def test_map_build_chains_real_frames_without_poses(shared_data, tmp_path):
    frames = tmp_path / "dji"
    frames.mkdir()
    for name in ("DJI_0025_1000px.jpg", "DJI_0026_1000px.jpg"):
        shutil.copy(shared_data / "aerial" / name, frames / name)
    out = subprocess.run([PY, "-m", "fleetd.cli.main", "map", "build", str(frames), "--out", str(tmp_path / "o"),
                          "--res-m", "1.0", "--no-progress"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    report = json.loads((tmp_path / "o/report.json").read_text())
    assert report["placed"] == 2 and report["registered"] == 1
    meta = json.loads((tmp_path / "o/map.json").read_text())
    assert meta["mosaic"]["posed"] is False
    h, w = cv2.imread(str(tmp_path / "o/mosaic.png")).shape[:2]
    assert h >= 750 + 200   # the second frame extends the first by about 208 px
