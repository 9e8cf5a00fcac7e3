"""The simulated camera is consistent with its pose: a marker at a known world position is found
at the pixel the camera model predicts."""
import math

import cv2
import numpy as np
import pytest

from fleetd.perception.camera_model import CameraModel
from sim_backends.models.nadir_camera import (
    ARUCO_DICT,
    CameraPose,
    GroundTexture,
    NadirCamera,
    RobotMark,
    project,
)

CAM = CameraModel(width_px=960, height_px=720, fx_px=1100.0, fy_px=1100.0)
TEXTURE = GroundTexture((-20.0, -20.0, 20.0, 20.0), 0.05, np.random.default_rng(1))


def detect(frame):
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(ARUCO_DICT), cv2.aruco.DetectorParameters())
    corners, ids, _ = detector.detectMarkers(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
    return {} if ids is None else {int(i): c.reshape(4, 2) for i, c in zip(ids.ravel(), corners)}


@pytest.mark.parametrize("pose", [CameraPose(0.0, 0.0, 12.0, 0.0), CameraPose(2.0, -1.0, 15.0, 0.7),
                                  CameraPose(-3.0, 2.0, 10.0, -2.4, roll=0.03, pitch=-0.02)],
                         ids=["nadir", "yawed", "tilted"])
def test_markers_appear_where_the_model_predicts(pose):
    offsets = [(1.0, 1.5, 0.3), (-2.0, -1.0, -1.2), (0.5, -2.0, 2.0)]   # around the point below the drone
    robots = [RobotMark(pose.x + dx, pose.y + dy, yaw, 0.25, k + 1) for k, (dx, dy, yaw) in enumerate(offsets)]
    cam = NadirCamera(CAM, TEXTURE, noise_std=0.0)
    frame, h = cam.render(pose, TEXTURE.image, robots, np.random.default_rng(0))
    for r in robots:
        u, v = project(h, np.array([[r.x, r.y]]))[0]
        assert 40 < u < CAM.width_px - 40 and 40 < v < CAM.height_px - 40, "the test's robots must be in view"
    found = detect(frame)
    assert set(found) == {1, 2, 3}
    for r in robots:
        predicted = project(h, np.array([[r.x, r.y]]))[0]
        centre = found[r.marker_id].mean(axis=0)
        assert np.linalg.norm(centre - predicted) < 1.0, (r.marker_id, centre, predicted)


def test_the_image_centre_is_below_the_drone_and_up_is_forward():
    pose = CameraPose(3.0, 4.0, 20.0, math.pi / 2)   # facing north
    h = NadirCamera(CAM, TEXTURE).render(pose, TEXTURE.image, [], np.random.default_rng(0))[1]
    centre = project(h, np.array([[3.0, 4.0]]))[0]
    assert centre == pytest.approx((CAM.cx, CAM.cy), abs=1e-6)
    ahead = project(h, np.array([[3.0, 6.0]]))[0]    # 2 m north: straight up in the image
    assert ahead[0] == pytest.approx(CAM.cx, abs=1e-6) and ahead[1] == pytest.approx(CAM.cy - 2.0 * 1100 / 20, abs=1e-6)


def test_noise_and_exposure_change_the_pixels_not_the_geometry():
    pose = CameraPose(0.0, 0.0, 12.0, 0.4)
    robots = [RobotMark(1.0, 0.5, 0.0, 0.25, 7)]
    clean, h = NadirCamera(CAM, TEXTURE).render(pose, TEXTURE.image, robots, np.random.default_rng(0))
    noisy, h2 = NadirCamera(CAM, TEXTURE, noise_std=6.0).render(pose, TEXTURE.image, robots, np.random.default_rng(0),
                                                              exposure=0.7)
    assert np.allclose(h, h2)
    assert noisy.mean() < clean.mean() * 0.8
    assert 7 in detect(noisy)
