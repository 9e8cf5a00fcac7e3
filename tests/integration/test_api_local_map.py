"""The leader's scans over the bus reach the station's SLAM: the lidar map is served by
``GET /api/v1/map/local`` and the leader's agent is sent SLAM fixes, over a real Zenoh bus."""
import math

import cv2
import numpy as np
import pytest

from agents.wire.messages import LidarScan, Pose2D, SlamFix
from fleetd.config import StationConfig
from fleetd.runtime.station_runtime import StationRuntime
from sim_backends.models.lidar import cast_rays
from tests.conftest import api_client, wait_for
from tests.integration.test_api import KEYS, bring_online

WALLS = np.array([(6, -4, 6, 4), (6, 4, -3, 4), (-3, 4, -3, -4), (-3, -4, 6, -4), (2, 1, 3, 1), (3, 1, 3, 2.5)], float)


@pytest.fixture
def station(bus_mesh):
    cfg = StationConfig.model_validate({"bus": bus_mesh.config().model_dump(), "planner": "jump_point",
                                        "map": {"bounds_m": [-20, -20, 40, 20]}})
    rt = StationRuntime(cfg)
    rt.start()
    robots = bus_mesh()
    client = api_client(rt)
    yield client, rt, robots
    client.close()
    rt.close()


def scan_at(x: float, stamp: float) -> LidarScan:
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    r = cast_rays((x, 0.0), angles, 12.0, WALLS, np.zeros((0, 3)))
    pose = Pose2D(x_m=x, y_m=0.0, yaw_rad=0.0)
    return LidarScan(stamp_s=stamp, robot_id="r1", angle_min_rad=-math.pi, angle_increment_rad=2 * math.pi / 360,
                     range_max_m=12.0, ranges_m=tuple(r.tolist()), pose=pose, odom=pose)


def test_local_map_and_slam_fixes_from_the_leaders_scans(station):
    client, rt, robots = station
    assert client.get("/api/v1/map/local").status_code == 200           # empty but served: all unknown
    bring_online(client, robots, ids=("r1",))
    fixes = robots.inbox(KEYS.robot_slam_fix("r1"), SlamFix, capacity=64)
    got: list[SlamFix] = []

    def mapped():
        for k in range(8):
            robots.publish(KEYS.robot_scan("r1"), scan_at(-1.0 + 0.4 * k, 100.0 + k), reliable=True)
        got.extend(f for _, f in fixes.drain())
        r = client.get("/api/v1/map/local")
        img = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_GRAYSCALE)
        return got and (img == 0).sum() > 50 and (img == 254).sum() > 500 and r

    r = wait_for(mapped, 20, "the lidar map in GET /map/local and SLAM fixes for r1", poll_s=0.3)
    assert r.headers["content-type"] == "image/png" and r.headers["X-Map-Resolution"] == "0.25"
    x0, y0 = (float(v) for v in r.headers["X-Map-Origin"].split(","))
    assert (x0, y0) == (-20.0, -20.0)
    img = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_GRAYSCALE)
    row = img.shape[0] - 1 - int((0.0 - y0) / 0.25)                    # north up: row 0 is the top
    assert img[row, int((6.05 - x0) / 0.25)] == 0                      # the east wall, 6 m out
    assert img[row, int((1.0 - x0) / 0.25)] == 254                     # the room between, free
    fix = got[-1]
    assert fix.robot_id == "r1" and fix.std_m > 0 and abs(fix.y_m) < 0.2 and fix.keyframes >= 1
