"""`fleet-sim run --headless --record FILE` on the waypoints_ae mission, read back and replayed:
the file holds what the run did, Foxglove's channels fit their schemas, and `fleetd replay`
takes the same decisions, or sets another planner's beside them."""
import json
import subprocess
import sys

import pytest

from fleetd.recording.reading import export, info
from tests.integration.recording.conftest import check_recording

FLEET = "fleet/default"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "waypoints_ae.mcap"
    r = subprocess.run([sys.executable, "-m", "sim_backends.cli.main", "run", "--scenario", "waypoints_ae",
                        "--headless", "--record", str(path)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return path, json.loads(r.stdout.strip().splitlines()[-1])


def test_the_file_holds_the_run(recorded):
    path, metrics = recorded
    counts = check_recording(path)
    d = info(path)
    assert d["fleetd"]["scenario"] == "waypoints_ae" and d["fleetd"]["runtime"] == "inprocess"
    assert abs(d["end_s"] - metrics["sim_time_s"]) < 0.1
    # The bus as the station saw it: every state it was handed (on its key: the tape's bulk), a
    # command per robot and step, every scan forwarded (and the tape's exact copy).
    steps = counts["/fleetd/input/step"]
    for rid in ("r1", "r2", "r3", "r4"):
        assert 1.2 * steps <= counts[f"{FLEET}/robot/{rid}/state"] <= 1.3 * steps    # 25 Hz against 20 Hz
        assert counts[f"{FLEET}/robot/{rid}/cmd"] == steps
    assert "/fleetd/input/robot_state" not in counts
    assert counts[f"{FLEET}/robot/r1/scan"] == counts["/fleetd/input/scan"] == counts["/robots/r1/scan"]
    # The decisions, the map and the Foxglove view.
    events = [json.loads(line) for line in _export(path, "/fleetd/events")]
    reached = [e for e in events if e["kind"] == "goal_reached"]
    assert len(reached) == metrics["goals_reached"] == metrics["goals_total"]
    assert [e["seq"] for e in events] == list(range(1, len(events) + 1)), "every event, in order"
    assert counts["/events/log"] == len(events)
    plans = [json.loads(line) for line in _export(path, "/fleetd/decisions/plan")]
    assert plans and all(p["waypoints"] and p["planner"] == metrics["planner"] for p in plans[1:])
    for topic in ("/tf", "/map/route", "/map/obstacles", "/map/occupancy", "/map/mosaic", "/drone/drone1/camera",
                  f"{FLEET}/drone/drone1/frame", f"{FLEET}/sim/truth"):
        assert counts.get(topic, 0) > 0, f"nothing on {topic}"
    tf = json.loads(_export(path, "/tf")[-1])
    assert {t["child_frame_id"] for t in tf["transforms"]} == {"r1", "r2", "r3", "r4", "drone"}


def _export(path, topic):
    import io

    buf = io.StringIO()
    export(path, [topic], "jsonl", buf)
    return buf.getvalue().splitlines()


def test_csv_export_and_info_from_the_command_line(recorded):
    path, _ = recorded
    r = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "record", "export", str(path), "--topic",
                        f"{FLEET}/robot/r2/state", "--format", "csv"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    header, first = r.stdout.splitlines()[:2]
    assert header.startswith("log_time_s,topic,") and "pose.x_m" in header and first.count(",") == header.count(",")
    r = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "record", "info", str(path)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0 and "finished" in r.stdout and "/fleetd/input/step" in r.stdout


def test_replay_takes_the_same_decisions(recorded):
    path, metrics = recorded
    r = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "replay", str(path), "--json"], capture_output=True,
                       text=True, timeout=600)
    report = json.loads(r.stdout)
    assert r.returncode == 0 and report["same"], report["first_difference"]
    assert report["decisions"]["recorded"] == report["decisions"]["replayed"] > 10
    assert report["commands"]["recorded"] == report["commands"]["identical"] > 1000
    assert report["kinds"]["goal_reached"] == metrics["goals_total"]


def test_replay_with_another_planner_sets_both_side_by_side(recorded):
    path, metrics = recorded
    assert metrics["planner"] == "jump_point"
    r = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "replay", str(path), "--planner", "astar"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    out = r.stdout
    assert "SAME decisions" in out and "with planner=astar" in out
    row = next(line for line in out.splitlines() if line.strip().startswith("planner "))
    assert "jump_point" in row and "astar" in row
    assert "route length" in out and "exp" in out
    bad = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "replay", str(path), "--planner", "warp"],
                         capture_output=True, text=True, timeout=600)
    assert bad.returncode == 2 and "unknown planner 'warp'" in bad.stderr


def test_the_map_is_built_again_from_the_recording(recorded, tmp_path):
    path, metrics = recorded
    out = tmp_path / "map"
    r = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "map", "build", str(path), "--out", str(out),
                        "--no-progress"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    report = json.loads((out / "report.json").read_text())
    assert report["frames"] > 20 and report["placed"] >= report["frames"] - 3
    assert report["obstacles"] >= 1 and (out / "mosaic.png").stat().st_size > 10000
    bad = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "map", "build", str(tmp_path / "none.mcap"),
                          "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "no such recording" in bad.stderr
