"""fleetd records its missions: the file of a real distributed mission read back against the
test's own bus session, downloaded through the API, replayed into the same decisions, left by
a SIGKILL and repaired at the next start; a recorder that cannot write never stops a mission."""
import json
import subprocess
import sys
import threading
import time
import urllib.request

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader

from agents.transport.bus import Bus
from agents.wire.keys import FleetKeys
from agents.wire.messages import RobotState, SlotCommand
from fleetd.recording.mcap_sink import is_finished
from fleetd.recording.reading import read
from tests.conftest import free_port, wait_for
from tests.e2e.conftest import MISSION_TIMEOUT_S, mission_wait_s, start_stack
from tests.integration.recording.conftest import check_recording

pytestmark = pytest.mark.e2e


class Listener:
    """The test's own bus session: every slot command and robot state it hears, by key."""

    def __init__(self, stack):
        self.keys = FleetKeys(stack.fleet)
        self.bus = Bus(stack.bus_for("observer", listen=f"tcp/127.0.0.1:{free_port()}"))
        self.lock = threading.Lock()
        self.cmds: dict[str, set] = {}
        self.states: dict[str, list[float]] = {}
        self.bus.subscribe(f"{self.keys.root}/robot/*/cmd", SlotCommand, self._on_cmd)
        self.bus.subscribe(self.keys.robot_state("*"), RobotState, self._on_state)

    def _on_cmd(self, key, m: SlotCommand) -> None:
        with self.lock:
            self.cmds.setdefault(key, set()).add((m.stamp_s, m.seq))

    def _on_state(self, key, m: RobotState) -> None:
        with self.lock:
            self.states.setdefault(key, []).append(m.stamp_s)

    def close(self):
        self.bus.close()


def _mission_done(stack, goals):
    def done():
        _, fleet = stack.request("GET", "/fleet")
        return fleet["mission"]["goals_reached"] == goals and fleet["coordinator_state"] == "initial" and fleet
    return wait_for(done, mission_wait_s(stack), "the mission to end", poll_s=0.5)


def _get_bytes(stack, path):
    req = urllib.request.Request(stack.api + path, headers={"Authorization": f"Bearer {stack.token}"})
    with urllib.request.urlopen(req, timeout=30) as resp:
        return resp.read(), resp.headers


def _live_view(port: int, robots: set[str]) -> None:
    """Foxglove's WebSocket protocol, as its app speaks it: the channels advertised, /tf subscribed,
    its binary messages decoded against the schema the server sent."""
    import base64

    import websockets.sync.client

    from fleetd.recording.protobuf_schemas import parse_protobuf

    with websockets.sync.client.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
        channels: dict[str, dict] = {}
        deadline = time.monotonic() + 60
        while not {"/tf", "/events/log", "/fleetd/events"} <= set(channels) and time.monotonic() < deadline:
            m = ws.recv(timeout=30)
            if isinstance(m, str) and json.loads(m)["op"] == "advertise":
                channels.update({c["topic"]: c for c in json.loads(m)["channels"]})
        assert {"/tf", "/events/log", "/fleetd/events"} <= set(channels), sorted(channels)
        assert not any(t.startswith("/fleetd/input/") for t in channels), "the tape is not shown live"
        tf = channels["/tf"]
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": tf["id"]}]}))
        while True:
            m = ws.recv(timeout=30)
            if isinstance(m, bytes) and m[0] == 1 and int.from_bytes(m[1:5], "little") == 7:
                break
        msg = parse_protobuf(tf["schemaName"], base64.b64decode(tf["schema"]), m[13:])
        assert {t.child_frame_id for t in msg.transforms} == robots


@pytest.mark.timeout(MISSION_TIMEOUT_S)
def test_a_mission_is_recorded_downloaded_replayed_and_survives_sigkill(tmp_path):
    live_port = free_port()
    stack = start_stack("default", tmp_path, station_overrides={"recording.foxglove_port": live_port})
    listener = Listener(stack)
    recordings = stack.run_dir / "data" / "recordings"
    try:
        stack.wait_online(timeout_s=90)
        assert stack.request("GET", "/fleet")[1]["recorder"]["live_port"] == live_port
        _live_view(live_port, {r.id for r in stack.scenario.robots})
        status, body = stack.request("POST", "/mission/resume")       # refused, and audited as such
        assert status == 409
        stack.start_mission()
        fleet = _mission_done(stack, len(stack.scenario.mission.goals_m))
        rec = fleet["recorder"]
        assert rec["enabled"] and rec["ok"] and rec["error"] is None and rec["dropped"] == 0
        # The mission's file was closed at its end; the next is open.
        files = wait_for(lambda: (lambda r: len(r[1]) >= 1 and any(f["finished"] for f in r[1]) and r[1])(
            stack.request("GET", "/recordings")), 60, "the mission's file to be closed")
        mission_file = next(f for f in files if f["finished"])
        data, headers = _get_bytes(stack, f"/recordings/{mission_file['id']}")
        assert data == (recordings / mission_file["id"]).read_bytes() and headers["X-Recording-Finished"] == "true"
        assert stack.request("GET", "/recordings/..%2Fusers.json")[0] == 404
        with listener.lock:
            heard_cmds = {k: set(v) for k, v in listener.cmds.items()}

        # Another mission, back to the start (the group turns round), killed half way.
        x0, y0, _ = stack.scenario.leader.pose
        status, _ = stack.request("POST", "/mission/goals", {"goals": [{"x_m": x0, "y_m": y0}]})
        assert status == 200 and stack.request("POST", "/mission/start")[0] == 200
        wait_for(lambda: stack.request("GET", "/fleet")[1]["coordinator_state"] == "keep_formation", 120,
                 "the second mission to be under way", poll_s=0.3)
        stamp_before_kill = stack.request("GET", "/fleet")[1]["clock_s"]
        time.sleep(4.0)
        with listener.lock:
            last_heard = max(max(v) for v in listener.states.values())
        stack.kill("fleetd")
        open_files = [p for p in recordings.glob("*.mcap") if not is_finished(p)]
        assert len(open_files) == 1, "the killed fleetd left its file unfinished"
        killed = open_files[0]
        got = 0
        last_state = 0.0
        with open(killed, "rb") as f:
            with pytest.raises(EndOfFile):
                for _s, ch, m in NonSeekingReader(f, validate_crcs=True).iter_messages(log_time_order=False):
                    got += 1
                    if ch.topic.endswith("/state") and ch.topic.startswith("fleet/"):
                        last_state = max(last_state, m.log_time / 1e9)
        assert got > 100 and last_state > stamp_before_kill
        # At most the last chunk (1 s of wall time: 4 s simulated at 4x) and the queue went with the kill.
        assert last_heard - last_state < (1.0 + 2.0) * stack.speed, (last_heard, last_state)

        # fleetd started again repairs the file at its start.
        stack.start(["fleetd"])
        stack.wait_online(timeout_s=90)
        wait_for(lambda: is_finished(killed), 60, "the killed file to be repaired")
    finally:
        listener.close()
        stack.stop()

    # Every file reads back whole; the mission's holds what the test's own session heard.
    mission_path = recordings / mission_file["id"]
    for p in sorted(recordings.glob("*.mcap")):
        check_recording(p)
    rec, messages = read(mission_path)
    recorded_cmds: dict[str, set] = {}
    audit = []
    taped_scans = 0
    for ch, m in messages:
        assert ch.topic != "/fleetd/input/scan", "fleetd tapes the scans it took as their wire bytes"
        if ch.metadata.get("fleetd.pattern") == "robot/*/scan":
            assert m.sequence > 0, "a scan on its key is the one the station took, in the tape's order"
            taped_scans += 1
        if ch.metadata.get("fleetd.pattern") == "robot/*/cmd":
            d = json.loads(m.data)
            recorded_cmds.setdefault(ch.topic, set()).add((d["stamp_s"], d["seq"]))
        elif ch.topic == "/fleetd/audit":
            audit.append(json.loads(m.data))
    assert taped_scans > 10
    assert set(recorded_cmds) == set(heard_cmds) and len(recorded_cmds) == len(stack.scenario.robots)
    for key, heard in heard_cmds.items():
        lo, hi = min(heard)[0], max(recorded_cmds[key])[0]     # both listening, and the file open
        assert {c for c in heard if c[0] <= hi} == {c for c in recorded_cmds[key] if c[0] >= lo}, key
    resume = next(a for a in audit if a["path"] == "/api/v1/mission/resume")
    assert resume["status"] == 409 and resume["user"] == "operator" and resume["answer"]["error"]
    assert any(a["path"] == "/api/v1/mission/start" and a["status"] == 200 for a in audit)
    assert not any("token" in json.dumps(a).lower() and a["path"] == "/api/v1/session" for a in audit)

    # The mission replays into the same decisions and slot commands.
    r = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "replay", str(mission_path), "--json"],
                       capture_output=True, text=True, timeout=600)
    report = json.loads(r.stdout)
    assert r.returncode == 0 and report["same"], report["first_difference"]
    assert report["kinds"]["goal_reached"] == len(stack.scenario.mission.goals_m)
    assert report["kinds"]["coordinator_transition"] >= 3 and report["commands"]["identical"] > 100


@pytest.mark.timeout(MISSION_TIMEOUT_S)
def test_a_recorder_that_cannot_write_never_stops_the_mission(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(ro)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a read-only tmpfs here ({r.stderr.strip()}): needs root, as CI runs")
    try:
        stack = start_stack("default", tmp_path, station_overrides={"recording.dir": str(ro)})
        try:
            stack.wait_online(timeout_s=90)
            stack.start_mission()
            fleet = _mission_done(stack, len(stack.scenario.mission.goals_m))
            rec = fleet["recorder"]
            assert rec["enabled"] and not rec["ok"] and "Read-only file system" in rec["error"]
            assert fleet["collisions"] == 0
            assert "Read-only file system" in stack.log_tail("fleetd", 400)
        finally:
            stack.stop()
    finally:
        subprocess.run(["umount", str(ro)])
