"""fleetd's DroneLink against the simulated drone over real UDP on loopback."""
import math
import signal
import socket
import subprocess
import sys

import pytest

from agents.geometry.geodesy import LocalFrame
from fleetd.config import OriginConfig
from fleetd.drone import CommandDenied, LinkDown, LinkState
from fleetd.drone.mavlink_link import MavlinkDroneLink, load_signing_key
from fleetd.drone.telemetry_book import arming_readiness
from sim_backends.runtime.drone_runner import SimDrone
from sim_backends.config.scenario import DroneSpec
from tests.conftest import free_port, wait_for

SPEED = 8.0
ORIGIN = OriginConfig()
FRAME = LocalFrame(ORIGIN.lat_deg, ORIGIN.lon_deg, ORIGIN.alt_m)
QUICK = DroneSpec(estimator={"gps_fix_s": 0.5, "origin_s": 1.0, "arm_ready_s": 2.0})   # EKF ready in 2 simulated s


def ready(link, timeout_s=30):
    """Wait, as any user of the link must with ArduCopter, until the vehicle can be armed and flown."""
    return wait_for(lambda: arming_readiness(link.telemetry(), link.streams()) is None, timeout_s,
                    "the vehicle ready to arm")


def start_drone(port, key=None):
    d = SimDrone(QUICK, ORIGIN, f"udpout:127.0.0.1:{port}", speed_factor=SPEED, signing_key=key)
    d.start()
    return d


@pytest.fixture
def linked():
    port = free_port()
    link = MavlinkDroneLink(f"udpin:127.0.0.1:{port}", FRAME, heartbeat_timeout_s=2.0, gcs_heartbeat_hz=SPEED)
    drone = start_drone(port)
    assert link.wait_connected(15)
    yield link, drone, port
    link.close()
    drone.close()


def test_connects_and_reports_telemetry_in_the_local_frame(linked):
    link, drone, _ = linked
    ready(link)
    t = wait_for(lambda: (tl := link.telemetry()) and not math.isnan(tl.x_m) and tl.home and tl, 10, "telemetry")
    hx, hy = DroneSpec().home_m
    assert t.link is LinkState.CONNECTED and not t.armed and t.mode == "STABILIZE" and t.landed
    assert math.dist((t.x_m, t.y_m), (hx, hy)) < 0.05 and abs(t.alt_m) < 0.05
    assert math.dist(t.home[:2], (hx, hy)) < 0.05
    assert t.battery_pct == 100 and t.battery_v > 16


def test_a_refusal_is_a_typed_error_with_the_vehicle_reason(linked):
    link, _drone, _ = linked
    with pytest.raises(CommandDenied) as err:
        link.takeoff(10)
    assert err.value.result == "DENIED" and "GUIDED" in err.value.reason
    with pytest.raises(ValueError, match="GUIDED"):
        link.set_mode("SPORTY")


def test_arm_takeoff_goto_survey_mission_rtl_and_land(linked):
    link, drone, _ = linked
    ready(link)
    link.set_mode("GUIDED")
    link.arm()
    link.takeoff(10.0)
    wait_for(lambda: link.telemetry().alt_m > 9.5, 30, "the climb")
    assert link.telemetry().armed and not link.telemetry().landed
    link.goto(15.0, 5.0, 12.0)
    wait_for(lambda: (t := link.telemetry()) and math.dist((t.x_m, t.y_m, t.alt_m), (15, 5, 12)) < 0.5, 40, "goto")
    # A small survey flown as a mission, ending with RTL.
    lane = [(15.0, 5.0, 12.0), (15.0, 25.0, 12.0), (25.0, 25.0, 12.0), (25.0, 5.0, 12.0)]
    link.upload_mission(lane, end="rtl")
    assert len(drone.autopilot.mission) == len(lane) + 1
    link.set_mode("AUTO")
    wait_for(lambda: link.telemetry().mode == "AUTO", 10, "AUTO")
    # The lanes, then the mission's RTL item (seq 1 + lanes, home being 0) flown inside AUTO.
    wait_for(lambda: link.telemetry().mission_seq == len(lane) + 1, 90, "the survey lanes")
    modes = set()
    wait_for(lambda: (t := link.telemetry()) and modes.add(t.mode) is None and t.landed and not t.armed, 120,
             "the return and landing")
    assert modes == {"AUTO"}
    t = link.telemetry()
    assert math.dist((t.x_m, t.y_m), t.home[:2]) < 1.0


def test_land_command(linked):
    link, drone, _ = linked
    ready(link)
    link.set_mode("GUIDED")
    link.arm()
    link.takeoff(5.0)
    wait_for(lambda: link.telemetry().alt_m > 4.5, 30, "the climb")
    link.land()
    wait_for(lambda: (t := link.telemetry()) and t.landed and not t.armed, 60, "landing")


def drone_process(port):
    return subprocess.Popen([sys.executable, "-m", "sim_backends.cli.main", "drone", "--mavlink",
                             f"udpout:127.0.0.1:{port}", "--speed", str(SPEED)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_link_loss_and_recovery_with_the_vehicle_process():
    port = free_port()
    link = MavlinkDroneLink(f"udpin:127.0.0.1:{port}", FRAME, heartbeat_timeout_s=2.0, gcs_heartbeat_hz=SPEED)
    proc = drone_process(port)
    try:
        assert link.wait_connected(30)
        proc.send_signal(signal.SIGKILL)                     # the vehicle process dies
        proc.wait(10)
        wait_for(lambda: link.state is LinkState.LOST, 10, "the link to be reported lost")
        with pytest.raises(LinkDown):
            link.arm()
        with pytest.raises(LinkDown):
            link.goto(1, 1, 5)
        proc = drone_process(port)                           # and starts again
        wait_for(lambda: link.state is LinkState.CONNECTED, 30, "the link to come back")
        assert link.telemetry().reconnects == 1
        ready(link)                                          # the new vehicle process asked for its streams again
        link.set_mode("GUIDED")
    finally:
        link.close()
        proc.kill()
        proc.wait(10)


def test_losing_fleetds_heartbeats_puts_the_vehicle_in_rtl(linked):
    link, drone, _ = linked
    wait_for(lambda: link.params.get("FS_GCS_ENABLE") == 0, 10, "FS_GCS_ENABLE read on connect")   # ArduCopter's default
    drone.autopilot.params.set("FS_GCS_ENABLE", 1)           # as docs/drone.md tells the owner to
    drone.autopilot.params.set("FS_GCS_TIMEOUT", 3.0)
    ready(link)
    link.set_mode("GUIDED")
    link.arm()
    link.takeoff(6.0)
    wait_for(lambda: link.telemetry().alt_m > 5.5, 30, "the climb")
    stopped_at = drone.now
    link.close()                                             # fleetd goes away: no more GCS heartbeats
    wait_for(lambda: drone.autopilot.mode.name == "RTL", 20, "the vehicle's GCS failsafe")
    # The last heartbeat went out up to one heartbeat period (1 s simulated here) before `stopped_at`.
    assert 3.0 - 1.0 - 0.1 <= drone.now - stopped_at <= 3.0 + 0.5


def test_garbage_at_fleetds_link_is_ignored(linked):
    link, _drone, port = linked
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for junk in (b"\xfd" * 30, bytes(range(256)), b"hello"):
            s.sendto(junk, ("127.0.0.1", port))
    ready(link)
    link.set_mode("GUIDED")                                  # commands still go through
    wait_for(lambda: link.telemetry().mode == "GUIDED", 5, "the mode after the junk")
    assert link.state is LinkState.CONNECTED


def test_signed_link_and_a_wrong_key(tmp_path):
    key = bytes(range(32))
    path = tmp_path / "key.hex"
    path.write_text(key.hex())
    assert load_signing_key(path) == key
    port = free_port()
    link = MavlinkDroneLink(f"udpin:127.0.0.1:{port}", FRAME, signing_key=key)
    drone = start_drone(port, key=key)
    try:
        assert link.wait_connected(15)
        ready(link)
        link.set_mode("GUIDED")
        assert drone.autopilot.mode.name == "GUIDED"
    finally:
        link.close()
        drone.close()
    port = free_port()
    link = MavlinkDroneLink(f"udpin:127.0.0.1:{port}", FRAME, signing_key=bytes(32))   # wrong key
    drone = start_drone(port, key=key)
    try:
        assert not link.wait_connected(3)
        assert link.state is LinkState.CONNECTING
    finally:
        link.close()
        drone.close()
    bad = tmp_path / "bad.key"
    bad.write_text("abc")
    with pytest.raises(ValueError, match="32 bytes"):
        load_signing_key(bad)


def test_tcp_link():
    port = free_port()
    drone = SimDrone(DroneSpec(), ORIGIN, f"tcpin:127.0.0.1:{port}", speed_factor=SPEED)
    drone.start()
    link = MavlinkDroneLink(f"tcp:127.0.0.1:{port}", FRAME, gcs_heartbeat_hz=SPEED)
    try:
        assert link.wait_connected(20)
        ready(link)
        link.set_mode("GUIDED")
        wait_for(lambda: link.telemetry().mode == "GUIDED", 10, "GUIDED over TCP")
    finally:
        link.close()
        drone.close()


def test_video_frames_are_posed_by_the_links_telemetry(linked, tmp_path):
    import cv2
    import numpy as np

    from fleetd.perception.camera_model import CameraModel
    from fleetd.frames.posed import TelemetryPosedSource
    from fleetd.frames.video import VideoFrameSource

    link, _drone, _port = linked
    path = str(tmp_path / "clip.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video (needed to make the test clip)")
    for k in range(3):
        writer.write(np.full((48, 64, 3), 40 * k, np.uint8))
    writer.release()
    # A value the link has not had for stale_after_s reads NaN and leaves a frame unposed, and the
    # streams come in separate MAVLink messages: wait for a frame taken while all were fresh, and
    # compare it with a reading that is fresh too (between the two, a stream may go stale).
    def posed_frame():
        src = TelemetryPosedSource(VideoFrameSource(path), link, CameraModel(64, 48, 50.0, 50.0), "drone1")
        try:
            f = src.next_frame(1.0)
        finally:
            src.close()
        t = link.telemetry()
        fresh = math.isfinite(t.x_m) and math.isfinite(t.y_m)
        return f is not None and f.has_pose and fresh and (f, t)

    frame, t = wait_for(posed_frame, 30, "a video frame posed by the link's telemetry")
    assert frame.has_pose and frame.source == "drone1" and frame.camera.fx_px == 50.0
    assert (frame.x_m, frame.y_m) == pytest.approx((t.x_m, t.y_m), abs=0.5)


def test_a_quick_reboot_is_noticed_and_the_streams_asked_again():
    """A vehicle that reboots faster than the heartbeat timeout forgets every stream fleetd asked for
    and sends only heartbeats: its streams go missing, fleetd asks once more, and the answers' time
    since boot has gone back: fleetd drops the old values and asks for everything again (issue 15:
    the position had stayed frozen at its last value)."""
    port = free_port()
    link = MavlinkDroneLink(f"udpin:127.0.0.1:{port}", FRAME, heartbeat_timeout_s=5.0, gcs_heartbeat_hz=SPEED)
    drone = start_drone(port)
    try:
        ready(link)
        wait_for(lambda: drone.now > 40.0, 20, "40 simulated seconds since the vehicle booted")
        drone.close()                                        # off, and at once on again: a new boot, no streams
        drone = start_drone(port)
        # generous limits: the staleness is 3 s, but a busy machine delays the new process's start
        wait_for(lambda: not link.telemetry().has_position, 60, "the old position dropped as stale")
        wait_for(lambda: link.telemetry().reconnects == 1, 60, "the reboot noticed")
        assert link.state is LinkState.CONNECTED             # never lost: the heartbeat gap was short
        ready(link)                                          # a position again, because fleetd asked again
        wait_for(lambda: {s.state for s in link.streams()} == {"ok"}, 60, "every stream arriving again")
    finally:
        link.close()
        drone.close()
