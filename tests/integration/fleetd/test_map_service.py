"""The map service in a station runtime: camera frames over a real Zenoh bus, camera fixes back to the
agents' keys, and the map in the API."""
import time

import cv2
import numpy as np
import pytest

from agents.wire.frame import pack_frame
from agents.wire.keys import FleetKeys
from agents.wire.messages import (
    CameraFix,
    CameraFrameHeader,
    CameraIntrinsics,
    Pose2D,
    RobotAutomatonState,
    RobotRole,
    RobotState,
)
from fleetd.config import StationConfig
from fleetd.runtime.station_runtime import StationRuntime
from sim_backends.cli.survey_frames import PoseNoise, survey_frames
from sim_backends.config.scenario import load_scenario
from tests.conftest import api_client, wait_for

KEYS = FleetKeys("test")
SCENARIO = load_scenario("default")


@pytest.fixture(scope="module")
def flight():
    frames, cam = survey_frames(SCENARIO, 30.0, np.random.default_rng(5), PoseNoise(0.0, 0.0, 0.0))
    return frames[:10], cam


def mapping_station(bus_mesh, **extra) -> StationConfig:
    """A station on the test's bus mapping the default scenario's world, a new map every frame."""
    return StationConfig.model_validate({
        "bus": bus_mesh.config().model_dump(), "map": {"bounds_m": list(SCENARIO.world.bounds_m)},
        "mapping": {"layers_period_s": 0.0, "pose_std_m": 0.1, "yaw_std_deg": 0.3}, **extra})


@pytest.fixture
def station(bus_mesh):
    cfg = mapping_station(bus_mesh)
    rt = StationRuntime(cfg)
    rt.start()
    peer = bus_mesh()
    client = api_client(rt)
    yield client, rt, peer
    client.close()
    rt.close()


def announce_robots(peer):
    for r, marker in SCENARIO.marker_ids().items():
        spec = next(s for s in SCENARIO.robots if s.id == r)
        peer.publish(KEYS.robot_state(r), RobotState(
            stamp_s=0.0, robot_id=r, role=spec.role, pose=Pose2D(x_m=spec.pose[0], y_m=spec.pose[1], yaw_rad=0.0),
            v_mps=0.0, omega_radps=0.0, var_x_m2=0.04, var_y_m2=0.04, var_yaw_rad2=0.01,
            automaton=RobotAutomatonState.STATIONARY, marker_id=marker))


def send_frame(peer, k, f, cam):
    ok, jpeg = cv2.imencode(".jpg", f.image, [cv2.IMWRITE_JPEG_QUALITY, 90])
    r = f.reported
    header = CameraFrameHeader(stamp_s=k * 0.5, drone_id="drone1", seq=k, x_m=r.x, y_m=r.y, z_m=r.z, yaw_rad=r.yaw,
                               intrinsics=CameraIntrinsics(width_px=cam.width_px, height_px=cam.height_px,
                                                           fx_px=cam.fx_px, fy_px=cam.fy_px, cx_px=cam.cx, cy_px=cam.cy))
    peer.put_bytes(KEYS.drone_frame("drone1"), pack_frame(header, jpeg.tobytes()))


def test_frames_on_the_bus_build_the_map_and_robots_get_their_camera_fixes(station, flight):
    client, rt, peer = station
    frames, cam = flight
    assert client.get("/api/v1/map").json()["available"] is False
    assert client.get("/api/v1/map/mosaic.png").status_code == 404
    assert client.get("/api/v1/camera/latest.jpg").json()["error"] == "no_frame"
    fixes = peer.inbox(KEYS.robot_camera_fix("*"), CameraFix, capacity=64)
    time.sleep(0.5)   # let the subscriptions reach each other
    wait_for(lambda: (announce_robots(peer), len(rt.station.fleet.robots) == 4)[1], 10, "robot states at the station")
    peer.put_bytes(KEYS.drone_frame("drone1"), b"FLFR not a frame")   # dropped and counted, nothing else
    for k, f in enumerate(frames):
        send_frame(peer, k, f, cam)
        wait_for(lambda: rt.map.stats()["frames"] >= k + 1, 20, f"frame {k} processed")
    meta = client.get("/api/v1/map").json()
    assert meta["available"] and meta["frames"]["received"] == len(frames)
    assert meta["frames"]["registered"] == len(frames) - 1 and meta["frames"]["rejected"] == 0
    assert meta["mosaic"]["res_m"] == pytest.approx(0.1) and meta["occupancy"]["cells"]["free"] > 0
    png = client.get("/api/v1/map/mosaic.png")
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    img = cv2.imdecode(np.frombuffer(png.content, np.uint8), cv2.IMREAD_UNCHANGED)
    assert img.shape == (meta["mosaic"]["height_px"], meta["mosaic"]["width_px"], 4)
    assert 0 < (img[..., 3] > 0).mean() < 1
    occ = cv2.imdecode(np.frombuffer(client.get("/api/v1/map/occupancy.png").content, np.uint8), cv2.IMREAD_UNCHANGED)
    assert occ.shape == (meta["occupancy"]["height"], meta["occupancy"]["width"])
    assert set(np.unique(occ)) <= {0, 128, 255}
    obstacles = client.get("/api/v1/map/obstacles").json()["obstacles"]
    assert meta["obstacles"] == len(obstacles)
    for ob in obstacles:
        assert len(ob["polygon_m"]) >= 3 and ob["area_m2"] > 0
    assert rt.bus.drops.total >= 1
    # The robots near the start were seen from above: each got its fix, by its own marker.
    wait_for(lambda: len(rt.camera_fixes) == 4, 10, "camera fixes for all four robots")
    got = fixes.drain()
    assert got
    for key, fx in got:
        assert KEYS.robot_id_from(key) == fx.robot_id
        spec = next(s for s in SCENARIO.robots if s.id == fx.robot_id)
        assert np.hypot(fx.x_m - spec.pose[0], fx.y_m - spec.pose[1]) < 4 * fx.std_m
    robot = client.get("/api/v1/robots/r2").json()
    assert robot["marker_id"] == 2 and robot["camera"]["drone_id"] == "drone1"
    updates = [e["data"] for e in client.get("/api/v1/events", params={"kind": "map_updated"}).json()["events"]]
    assert updates and [u["version"] for u in updates] == sorted(u["version"] for u in updates)
    assert updates[-1]["version"] == meta["version"] and 0 < updates[-1]["frames"] <= len(frames)
    # Issue 13 part 9: the drone gone, the map stays (the mission goes on on it) and says it stopped growing
    last = rt.map.last_placed_s
    assert last == pytest.approx((len(frames) - 1) * 0.5)
    assert rt.map.growth(last + 1.0, "ok") == (True, None)
    growing, why = rt.map.growth(last + 20.0, "ok")
    assert not growing and "no frame placed for 20 s" in why
    assert not rt.map.growth(last + 1.0, "lost")[0] and "link is lost" in rt.map.growth(last + 1.0, "lost")[1]
    later = client.get("/api/v1/map").json()        # the station's wall clock is far past the frames' times
    assert later["available"] and later["growing"] is False and "no frame placed" in later["not_growing_because"]
    assert later["obstacles"] == meta["obstacles"]
    # the camera's newest frame, the markers it recognised outlined and named by robot: the first
    # frame (the robots in view) once more, as the newest
    n = len(frames)
    send_frame(peer, n, frames[0], cam)
    wait_for(lambda: rt.map.stats()["frames"] >= n + 1, 20, "the repeated frame processed")
    cam_frame = client.get("/api/v1/camera/latest.jpg")
    assert cam_frame.status_code == 200 and cam_frame.headers["content-type"] == "image/jpeg"
    assert cam_frame.headers["x-frame-seq"] == str(n)
    shown = cv2.imdecode(np.frombuffer(cam_frame.content, np.uint8), cv2.IMREAD_COLOR)
    assert shown.shape == frames[0].image.shape
    outlined = (shown[..., 0] < 60) & (shown[..., 1] > 200) & (shown[..., 2] > 200)     # the yellow outlines
    assert outlined.sum() > 100


def test_mapping_can_be_disabled(bus_mesh):
    cfg = StationConfig.model_validate({"bus": bus_mesh.config().model_dump(), "mapping": {"enabled": False}})
    rt = StationRuntime(cfg)
    try:
        client = api_client(rt)
        r = client.get("/api/v1/map")
        assert r.status_code == 404 and r.json()["error"] == "mapping_disabled"
    finally:
        rt.close()


def test_obstacles_the_drone_maps_block_planning(bus_mesh, flight):
    """The station is told of no obstacle; the drone's frames show three.  Once the map is derived
    they are in the planning grid: a goal on one is refused naming the drone map."""
    frames, cam = flight
    cfg = mapping_station(bus_mesh, planner="jump_point")
    rt = StationRuntime(cfg)
    rt.start()
    peer = bus_mesh()
    client = api_client(rt)
    try:
        time.sleep(0.5)
        wait_for(lambda: (announce_robots(peer), len(rt.station.fleet.robots) == 4)[1], 10, "robot states")
        rock = next(ob for ob in SCENARIO.world.obstacles if ob.name == "rock_north")
        centre = np.mean(np.asarray(rock.polygon_m), axis=0)
        goal = {"goals": [{"x_m": float(centre[0]), "y_m": float(centre[1])}]}
        assert client.post("/api/v1/mission/goals", json=goal).status_code == 200   # nothing known there yet
        for k, f in enumerate(frames):
            send_frame(peer, k, f, cam)
            wait_for(lambda: rt.map.stats()["frames"] >= k + 1, 20, f"frame {k} processed")
        wait_for(lambda: rt.station.route.layer.drone_cells > 0, 10, "the drone map's obstacles in the planning grid")
        r = client.post("/api/v1/mission/goals", json=goal)
        assert r.status_code == 422, r.json()
        assert r.json()["field"] == "body.goals.0" and "seen by the drone map" in r.json()["message"]
        mapped = client.get("/api/v1/map/obstacles").json()["obstacles"]
        assert len(mapped) >= 3
    finally:
        client.close()
        rt.close()


def test_the_map_to_map_transform_is_served(station):
    """GET /map/transform: the identity until S5 ties the map, then the tie with its confidence."""
    from tests.unit.fleetd.test_map_tie import drone_layers
    from fleetd.mapping.map_matching import Similarity2D
    from sim_backends.models.map_pairs import map_pair

    client, rt, _ = station
    before = client.get("/api/v1/map/transform").json()
    assert before["enabled"] and not before["tied"] and before["confidence"] is None
    assert before["transform"] == {"theta_deg": 0.0, "scale": 1.0, "tx_m": 0.0, "ty_m": 0.0}
    pair = map_pair(np.random.default_rng(3), local_centre_x=25.0, max_rotation_deg=0.0, max_shift_m=0.0,
                    max_scale=0.0)
    survey = Similarity2D(np.radians(-1.5), -1.0, 0.8, 1.0)
    outcome = rt.map.tie_to_slam(drone_layers(pair.boxes, survey), lambda keyframes: pair.local)
    assert outcome is not None and outcome.tied, outcome.reason if outcome else None
    after = client.get("/api/v1/map/transform").json()
    assert after["tied"] and after["last_tied"] and after["ties"] == 1 and after["confidence"] >= 0.75
    assert after["transform"]["theta_deg"] == pytest.approx(1.5, abs=0.5)
    assert rt.map.builder.tie == outcome.tie                       # the map's next layers use it
    # not due again before mapping.tie.period_s of frame time
    assert rt.map.tie_to_slam(drone_layers(pair.boxes, survey), lambda keyframes: pair.local) is None


def test_the_drone_map_survives_a_station_restart(bus_mesh, flight):
    """Issue 13 part 6: the mosaic, its georeference and its obstacles are kept in the data directory;
    a new fleetd serves the same map at once (no drone needed) and says it was restored."""
    frames, cam = flight
    cfg = mapping_station(bus_mesh)
    rt = StationRuntime(cfg)
    rt.start()
    peer = bus_mesh()
    client = api_client(rt)
    try:
        assert client.get("/api/v1/map").json()["restored"] is False
        time.sleep(0.5)
        for k, f in enumerate(frames[:6]):
            send_frame(peer, k, f, cam)
            wait_for(lambda: rt.map.stats()["frames"] >= k + 1, 20, f"frame {k} processed")
        before = client.get("/api/v1/map").json()
        png_before = client.get("/api/v1/map/mosaic.png").content
        obstacles_before = client.get("/api/v1/map/obstacles").json()["obstacles"]
    finally:
        client.close()
        rt.close()
    assert before["available"] and before["frames"]["registered"] == 5
    rt = StationRuntime(cfg)          # the same data directory: the test's HOME
    client = api_client(rt)
    try:
        after = client.get("/api/v1/map").json()
        assert after["available"] and after["restored"] and after["version"] == before["version"]
        assert after["frames"] == before["frames"] and after["tiles"] == before["tiles"]
        assert after["mosaic"]["px_to_world"] == before["mosaic"]["px_to_world"]
        assert after["growing"] is False and "restored" in after["not_growing_because"]
        a = cv2.imdecode(np.frombuffer(png_before, np.uint8), cv2.IMREAD_UNCHANGED)
        b = cv2.imdecode(np.frombuffer(client.get("/api/v1/map/mosaic.png").content, np.uint8), cv2.IMREAD_UNCHANGED)
        assert a.shape == b.shape
        both = (a[..., 3] > 0) & (b[..., 3] > 0)
        assert both.sum() > 0.99 * (a[..., 3] > 0).sum()
        assert np.abs(a[both].astype(int) - b[both].astype(int)).max() <= 1
        assert len(client.get("/api/v1/map/obstacles").json()["obstacles"]) == len(obstacles_before)
        # and it grows on from there
        rt.start()
        peer = bus_mesh()
        time.sleep(0.5)
        send_frame(peer, 6, frames[6], cam)
        wait_for(lambda: rt.map.stats()["frames"] >= before["frames"]["received"] + 1, 20, "frame 6 processed")
        grown = client.get("/api/v1/map").json()
        assert grown["frames"]["registered"] == 6 and grown["version"] > before["version"]
    finally:
        client.close()
        rt.close()
