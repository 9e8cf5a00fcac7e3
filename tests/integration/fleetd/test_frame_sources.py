"""Every FrameSource, on real files, a real video file and a real Zenoh bus."""
import math

import cv2
import numpy as np
import pytest

from agents.wire.codec import WireError
from agents.wire.frame import pack_frame, unpack_frame
from agents.wire.keys import FleetKeys
from agents.wire.messages import CameraFrameHeader, CameraIntrinsics
from fleetd.frames import make_frame_source
from tests.conftest import wait_for

INTR = CameraIntrinsics(width_px=64, height_px=48, fx_px=50.0, fy_px=50.0, cx_px=31.5, cy_px=23.5)


def image(k: int) -> np.ndarray:
    img = np.zeros((48, 64, 3), np.uint8)
    cv2.rectangle(img, (4 * k, 4), (4 * k + 10, 20), (255, 255, 255), -1)
    return img


def test_directory_with_poses(tmp_path):
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"img{k:03d}.png"), image(k))
    (tmp_path / "notes.txt").write_text("not an image")
    (tmp_path / "poses.csv").write_text("file,stamp_s,x_m,y_m,alt_m,yaw_rad\nimg000.png,10.0,1,2,30,0.5\n"
                                        "img002.png,12.0,3,4,31,0.6\n")
    src = make_frame_source("directory", path=tmp_path, rate_hz=2.0)
    frames = [src.next_frame(0) for _ in range(4)]
    assert frames[3] is None
    assert frames[0].has_pose and (frames[0].stamp_s, frames[0].x_m, frames[0].alt_m) == (10.0, 1.0, 30.0)
    assert not frames[1].has_pose and frames[1].stamp_s == 0.5
    assert frames[2].yaw_rad == 0.6 and np.array_equal(frames[2].image, image(2))


def test_directory_errors_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match="no images"):
        make_frame_source("directory", path=tmp_path)
    cv2.imwrite(str(tmp_path / "a.png"), image(0))
    (tmp_path / "poses.csv").write_text("file,t\na.png,1\n")
    with pytest.raises(ValueError, match="columns must be"):
        make_frame_source("directory", path=tmp_path)
    with pytest.raises(ValueError, match="known: bus, directory, video"):
        make_frame_source("carrier_pigeon")


def test_video_file(tmp_path):
    path = str(tmp_path / "clip.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video (needed to make the test clip)")
    for k in range(5):
        writer.write(image(k))
    writer.release()
    src = make_frame_source("video", url=path)
    frames = []
    while (f := src.next_frame(0)) is not None:
        frames.append(f)
    src.close()
    assert len(frames) == 5 and not frames[0].has_pose and frames[0].image.shape == (48, 64, 3)
    with pytest.raises(ValueError, match="cannot open"):
        make_frame_source("video", url=str(tmp_path / "missing.avi"))


def test_bus_frames_carry_the_pose(bus_mesh):
    camera, station = bus_mesh(), bus_mesh()
    src = make_frame_source("bus", bus=station, drone_id="d1")
    ok, jpeg = cv2.imencode(".jpg", image(2))
    header = CameraFrameHeader(stamp_s=5.0, drone_id="d1", seq=3, x_m=1.0, y_m=2.0, z_m=20.0, yaw_rad=0.4,
                               intrinsics=INTR)
    key = FleetKeys("test").drone_frame("d1")
    frame = wait_for(lambda: (camera.put_bytes(key, pack_frame(header, jpeg.tobytes())), src.next_frame(0.05))[1],
                     10, "a frame over the bus")
    assert (frame.stamp_s, frame.x_m, frame.y_m, frame.alt_m, frame.yaw_rad, frame.seq) == (5.0, 1.0, 2.0, 20.0, 0.4, 3)
    assert frame.image.shape == (48, 64, 3)
    assert float(np.abs(frame.image.astype(int) - image(2)).mean()) < 10   # JPEG is lossy
    camera.put_bytes(key, b"FLFRgarbage")                  # now that the link is up: dropped and counted
    wait_for(lambda: src.next_frame(0.05) is None and station.drops.total >= 1, 5, "the garbage frame to be counted")
    src.close()


def test_frame_codec_round_trip_and_errors():
    ok, jpeg = cv2.imencode(".jpg", image(1))
    header = CameraFrameHeader(stamp_s=1.0, drone_id="d1", seq=0, x_m=0, y_m=0, z_m=10, yaw_rad=0, intrinsics=INTR)
    h, j = unpack_frame(pack_frame(header, jpeg.tobytes()))
    assert h == header and j == jpeg.tobytes()
    with pytest.raises(ValueError):
        pack_frame(header, b"PNG...")
    for bad in (b"", b"XXXX" + b"\x00" * 10, pack_frame(header, jpeg.tobytes())[:20]):
        with pytest.raises(WireError):
            unpack_frame(bad)
    assert math.isfinite(h.z_m)
