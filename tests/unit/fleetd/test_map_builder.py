"""The global map from a simulated survey, against the simulator's ground truth (S1–S3, robots from above).

Two flights over the default scenario at 30 m: one with the telemetry the simulator reports
(exact position and yaw; the frames still carry unreported attitude jitter, sensor noise,
exposure changes and JPEG), one with GPS/compass-like telemetry noise added
(0.3 m, 0.5°, 0.2 m in altitude).
"""
import math

import cv2
import numpy as np
import pytest

from fleetd.config import MappingConfig
from fleetd.perception.camera_model import ground_homography
from fleetd.mapping.frame import Frame
from fleetd.station.map_builder import SEEN_WEIGHT, MapBuilder
from fleetd.mapping.occupancy import FREE, OCCUPIED, UNKNOWN
from fleetd.perception.obstacles import polygon_area
from sim_backends.cli.survey_frames import PoseNoise, robot_marks, survey_frames
from sim_backends.config.scenario import load_scenario
from tests.conftest import raster_polygons

SCENARIO = load_scenario("default")


def fly(noise: PoseNoise, cfg: MappingConfig, seed: int = 1):
    frames, cam = survey_frames(SCENARIO, 30.0, np.random.default_rng(seed), noise)
    builder = MapBuilder(cfg, SCENARIO.world.bounds_m, cam)
    placements = []
    for k, f in enumerate(frames):
        r = f.reported
        placements.append(builder.add_frame(Frame(k * 0.5, f.image, r.x, r.y, r.z, r.yaw, seq=k, camera=cam)))
    return frames, cam, builder, placements


def geometric_error_px(frames, cam, builder, placements, use_pose=False):
    """Distance between where each frame's pixels land in the map and where they truly are, in mosaic pixels."""
    xs, ys = np.meshgrid(np.linspace(0, cam.width_px - 1, 9), np.linspace(0, cam.height_px - 1, 7))
    pts = np.column_stack([xs.ravel(), ys.ravel(), np.ones(xs.size)])
    out = []
    for f, p in zip(frames, placements):
        if p.image_to_plane is None:
            continue
        truth = np.linalg.inv(ground_homography(cam, f.truth))
        est = np.linalg.inv(ground_homography(cam, f.reported)) if use_pose else builder.georef.matrix() @ p.image_to_plane
        a, b = pts @ truth.T, pts @ est.T
        out.append(np.hypot(*(a[:, :2] / a[:, 2:] - b[:, :2] / b[:, 2:]).T) / builder.cfg.res_m)
    return np.concatenate(out)


@pytest.fixture(scope="module")
def sim_telemetry():
    return fly(PoseNoise(0.0, 0.0, 0.0), MappingConfig(pose_std_m=0.1, yaw_std_deg=0.3))


@pytest.fixture(scope="module")
def noisy_telemetry():
    return fly(PoseNoise(), MappingConfig(pose_std_m=0.3, yaw_std_deg=0.5))


def test_every_frame_is_placed_and_the_mosaic_is_within_2_px(sim_telemetry):
    frames, cam, builder, placements = sim_telemetry
    assert builder.stats.rejected_total == 0 and builder.stats.registered == len(frames) - 1
    err = geometric_error_px(*sim_telemetry)
    pose_only = geometric_error_px(*sim_telemetry, use_pose=True)
    assert np.percentile(err, 95) <= 2.0, np.percentile(err, 95)
    assert err.mean() < pose_only.mean()   # registration removes part of the unreported jitter


def test_registration_corrects_noisy_telemetry(noisy_telemetry):
    err = geometric_error_px(*noisy_telemetry)
    pose_only = geometric_error_px(*noisy_telemetry, use_pose=True)
    assert err.mean() <= 2.0, err.mean()
    assert err.mean() < 0.5 * pose_only.mean(), (err.mean(), pose_only.mean())


def test_obstacle_polygons_match_the_true_obstacles(sim_telemetry):
    layers = sim_telemetry[2].layers(12.0)
    detected = [raster_polygons([p]) for p in layers.obstacles_m]
    assert len(layers.obstacles_m) == len(SCENARIO.world.obstacles), [len(p) for p in layers.obstacles_m]
    for ob in SCENARIO.world.obstacles:
        truth = raster_polygons([ob.polygon_m])
        iou = max((truth & d).sum() / (truth | d).sum() for d in detected)
        assert iou >= 0.9, (ob.name, iou)
    for p in layers.obstacles_m:
        assert 3 <= len(p) <= 12   # simplified, not a pixel staircase


def test_occupancy_is_inflated_and_unknown_where_unseen(sim_telemetry):
    builder = sim_telemetry[2]
    occ = builder.layers(12.0).occupancy
    inflate = builder.cfg.occupancy.inflate_m
    assert occ.value_at(43.0, -6.0) == OCCUPIED                    # inside wall_east
    assert occ.value_at(42.0 - 0.5 * inflate, -6.0) == OCCUPIED     # within the robot radius of it
    assert occ.value_at(40.5, -6.0) == FREE
    assert occ.value_at(30.0, 0.0) == FREE
    assert occ.value_at(80.0, 0.0) == UNKNOWN                       # never flown over
    c = occ.counts()
    assert c["unknown"] > 0 and c["free"] > 10 * c["occupied"] > 0


def test_robots_seen_from_above_within_5_cm(sim_telemetry):
    _frames, _cam, builder, placements = sim_telemetry
    truth = {m.marker_id: m for m in robot_marks(SCENARIO)}
    fixes: dict[int, list] = {}
    for p in placements:
        for fx in p.fixes:
            t = truth[fx.marker_id]
            e = math.hypot(fx.x_m - t.x, fx.y_m - t.y)
            assert e <= 4 * fx.std_m, (fx, e)                       # the reported variance is honest
            assert abs(math.remainder(fx.yaw_rad - t.yaw, math.tau)) < math.radians(3)
            fixes.setdefault(fx.marker_id, []).append(fx)
    assert set(fixes) == set(truth)
    for mid, fl in fixes.items():   # fused by inverse variance, as the agent does (S11)
        w = np.array([1 / f.std_m ** 2 for f in fl])
        x, y = np.array([f.x_m for f in fl]) @ w / w.sum(), np.array([f.y_m for f in fl]) @ w / w.sum()
        assert math.hypot(x - truth[mid].x, y - truth[mid].y) <= 0.05, mid


def test_a_frame_that_does_not_register_is_rejected_and_counted():
    frames, cam = survey_frames(SCENARIO, 30.0, np.random.default_rng(3), PoseNoise(0.0, 0.0, 0.0))
    builder = MapBuilder(MappingConfig(), SCENARIO.world.bounds_m, cam)
    for k, f in enumerate(frames[:3]):
        r = f.reported
        builder.add_frame(Frame(k, f.image, r.x, r.y, r.z, r.yaw, seq=k, camera=cam))
    before = {key: t.acc.copy() for key, t in builder.mosaic.tiles.items()}
    junk = np.random.default_rng(0).integers(0, 255, frames[3].image.shape, dtype=np.uint8)
    r = frames[3].reported
    out = builder.add_frame(Frame(3, junk, r.x, r.y, r.z, r.yaw, seq=3, camera=cam))
    assert out.status == "rejected" and out.reason.startswith("registration_failed")
    assert builder.stats.rejected["registration_failed"] == 1
    assert all(np.array_equal(before[k], t.acc) for k, t in builder.mosaic.tiles.items())   # nothing smeared in
    low = builder.add_frame(Frame(4, frames[4].image, r.x, r.y, 0.5, r.yaw, seq=4, camera=cam))
    assert low.status == "rejected" and "altitude" in low.reason


def test_frames_without_poses_chain_by_registration(shared_data):
    a = cv2.imread(str(shared_data / "aerial/DJI_0025_1000px.jpg"))
    b = cv2.imread(str(shared_data / "aerial/DJI_0026_1000px.jpg"))
    builder = MapBuilder(MappingConfig(res_m=1.0), (-500.0, -500.0, 500.0, 500.0), unposed_m_per_px=1.0)
    assert builder.add_frame(Frame(0.0, a)).status == "seeded"
    second = builder.add_frame(Frame(1.0, b))
    assert second.status == "registered"
    # Frame B's content is frame A's moved by (-13, -208) px: B's pixel (x, y) shows A's (x + 13, y + 208).
    first_to_plane = np.array([[1.0, 0, -(a.shape[1] - 1) / 2], [0, -1.0, (a.shape[0] - 1) / 2], [0, 0, 1]])
    got = second.image_to_plane @ np.array([500.0, 400.0, 1.0])
    want = first_to_plane @ np.array([513.0, 608.0, 1.0])
    assert math.hypot(*(got[:2] / got[2] - want[:2])) < 5.0


def kept(builder: MapBuilder) -> tuple[dict, dict]:
    """What the station keeps of a builder (issue 13 part 6): its state and every tile's PNG, through JSON."""
    import json

    return json.loads(json.dumps(builder.state())), {k: builder.mosaic.tile_png(k) for k in builder.mosaic.tiles}


def test_a_restored_builder_has_the_same_map_and_carries_on_as_the_original():
    """The mosaic, georeference and counts survive a restart: the restored builder's layers match the
    original's (tiles come back in 8 bits), and the next frames land where the original puts them."""
    frames, cam = survey_frames(SCENARIO, 30.0, np.random.default_rng(7), PoseNoise())
    cfg = MappingConfig(pose_std_m=0.3, yaw_std_deg=0.5)
    original = MapBuilder(cfg, SCENARIO.world.bounds_m, cam)

    def add(builder, k):
        r = frames[k].reported
        return builder.add_frame(Frame(k * 0.5, frames[k].image, r.x, r.y, r.z, r.yaw, seq=k, camera=cam))

    for k in range(10):
        add(original, k)
    assert original.mosaic.hot_tiles > 0 and original.fit.count == 10
    state, tiles = kept(original)
    restored = MapBuilder(cfg, SCENARIO.world.bounds_m, cam)
    restored.restore(state, tiles)
    assert restored.georef == original.georef and restored.fit == original.fit and restored.tie == original.tie
    assert restored.stats == original.stats and set(restored.mosaic.tiles) == set(original.mosaic.tiles)
    a, b = original.layers(5.0), restored.layers(5.0)
    assert np.array_equal(a.px_to_world, b.px_to_world) and a.seen.shape == b.seen.shape
    # a tile's weight comes back in 8 bits (as a cold tile's does): pixels at the seen threshold may flip
    _image, weight, _corner = original.mosaic.image()
    flipped = a.seen != b.seen
    assert np.abs(weight[flipped] - SEEN_WEIGHT).max() <= original.cfg.max_weight / 255
    both = a.seen & b.seen
    assert np.abs(a.image[both].astype(int) - b.image[both].astype(int)).max() <= 1
    assert len(a.obstacles_m) == len(b.obstacles_m) > 0
    assert a.occupancy.cells.shape == b.occupancy.cells.shape
    assert (a.occupancy.cells != b.occupancy.cells).mean() < 0.005   # the same flips, at the edge
    areas = sorted(polygon_area(p) for p in a.obstacles_m), sorted(polygon_area(p) for p in b.obstacles_m)
    assert np.allclose(*areas, rtol=0.05), areas
    for k in range(10, 14):
        pa, pb = add(original, k), add(restored, k)
        assert pa.status == pb.status == "registered"
        centre = np.array([(cam.width_px - 1) / 2, (cam.height_px - 1) / 2, 1.0])
        ca, cb = pa.image_to_world @ centre, pb.image_to_world @ centre
        assert math.dist(ca[:2] / ca[2], cb[:2] / cb[2]) < 0.02        # 2 cm: a fifth of a mosaic pixel


def test_a_map_kept_on_another_grid_is_refused_and_the_builder_keeps_its_own(sim_telemetry):
    state, tiles = kept(sim_telemetry[2])
    other = MapBuilder(MappingConfig(res_m=0.2), SCENARIO.world.bounds_m)
    with pytest.raises(ValueError, match="0.1 m/px"):
        other.restore(state, tiles)
    assert not other.mosaic.tiles and other.stats.frames == 0
    same = MapBuilder(sim_telemetry[2].cfg, SCENARIO.world.bounds_m)
    with pytest.raises(ValueError, match="BGRA PNG"):
        same.restore(state, {(0, 0): b"not a png"})
    with pytest.raises(ValueError, match="does not read back"):
        same.restore({k: v for k, v in state.items() if k != "fit"}, tiles)
    assert not same.mosaic.tiles
