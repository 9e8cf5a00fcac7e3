"""A simulated survey flight's frames, with the truth beside them (for tests, demos and ``fleetd map build``).

The drone flies the station's lawnmower (`fleetd.drone_guidance.survey.lawnmower`) over the
scenario's world at a fixed altitude; at each trigger point the simulated camera renders
the ground, the obstacles (all of them) and the robots at their start poses.  Each frame
comes with its true camera pose and with the pose the telemetry would report: the true one
plus Gaussian noise (GPS-like position, compass-like yaw, barometer-like altitude).

``write_survey`` saves the frames as JPEG with ``poses.csv`` (the reported poses, in the
format of `fleetd.frames.directory`) and ``truth.json`` (true poses, obstacles, robots).
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from fleetd.perception.camera_model import CameraModel, CameraPose
from fleetd.drone_guidance.survey import lawnmower
from sim_backends.models.nadir_camera import GroundTexture, NadirCamera, RobotMark
from sim_backends.world.camera_feed import TEXTURE_PAD_M
from sim_backends.config.scenario import Scenario


@dataclass(frozen=True)
class PoseNoise:
    position_m: float = 0.3
    yaw_rad: float = math.radians(0.5)
    altitude_m: float = 0.2


@dataclass(frozen=True)
class SurveyFrame:
    image: np.ndarray
    truth: CameraPose            # including the attitude jitter the frame was rendered with
    reported: CameraPose         # what telemetry says (no jitter, noisy position/yaw/altitude)


def robot_marks(scenario: Scenario) -> list[RobotMark]:
    ids = scenario.marker_ids()
    return [RobotMark(r.pose[0], r.pose[1], r.pose[2], r.radius_m, ids[r.id]) for r in scenario.robots]


def survey_frames(scenario: Scenario, alt_m: float, rng: np.random.Generator, noise: PoseNoise = PoseNoise(),
                  side_overlap: float = 0.6, front_overlap: float = 0.7) -> tuple[list[SurveyFrame], CameraModel]:
    spec = scenario.drone.camera if scenario.drone is not None else None
    if spec is None:
        raise ValueError(f"scenario {scenario.scenario.name!r} has no drone")
    cam = CameraModel(spec.width_px, spec.height_px, spec.fx_px, spec.fy_px)
    x0, y0, x1, y1 = scenario.world.bounds_m
    p = TEXTURE_PAD_M
    texture = GroundTexture((x0 - p, y0 - p, x1 + p, y1 + p), spec.texture_m_per_px,
                            np.random.default_rng(scenario.scenario.seed))
    ground = texture.with_obstacles([np.asarray(o.polygon_m, float) for o in scenario.world.obstacles])
    camera = NadirCamera(cam, texture, spec.marker_size_m, spec.noise_std, 0.0)
    marks = robot_marks(scenario)
    plan = lawnmower([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], alt_m, cam, side_overlap, front_overlap)
    frames = []
    for (ax, ay, _), (bx, by, _) in zip(plan.waypoints[:-1], plan.waypoints[1:]):
        length = math.hypot(bx - ax, by - ay)
        yaw = math.atan2(by - ay, bx - ax)
        n = max(1, int(math.floor(length / plan.trigger_spacing_m)))
        for i in range(n + 1):
            t = i / n
            x, y = ax + t * (bx - ax), ay + t * (by - ay)
            truth = CameraPose(x, y, alt_m, yaw, float(rng.normal(0, spec.jitter_rad)), float(rng.normal(0, spec.jitter_rad)))
            exposure = float(max(0.3, 1.0 + rng.normal(0.0, spec.exposure_std)))
            image, _ = camera.render(truth, ground, marks, rng, exposure)
            ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, spec.jpeg_quality])
            image = cv2.imdecode(jpeg, cv2.IMREAD_COLOR)
            reported = CameraPose(x + rng.normal(0, noise.position_m), y + rng.normal(0, noise.position_m),
                                  alt_m + rng.normal(0, noise.altitude_m), yaw + rng.normal(0, noise.yaw_rad))
            frames.append(SurveyFrame(image, truth, reported))
    return frames, cam


def write_survey(scenario: Scenario, out: Path, alt_m: float, seed: int = 0, noise: PoseNoise = PoseNoise()) -> int:
    """Render the survey into ``out`` (created); returns the number of frames."""
    frames, cam = survey_frames(scenario, alt_m, np.random.default_rng(seed), noise)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "poses.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["file", "stamp_s", "x_m", "y_m", "alt_m", "yaw_rad"])
        for k, fr in enumerate(frames):
            name = f"frame_{k:04d}.jpg"
            cv2.imwrite(str(out / name), fr.image, [cv2.IMWRITE_JPEG_QUALITY, 95])
            r = fr.reported
            w.writerow([name, f"{k * 0.5:.2f}", f"{r.x:.4f}", f"{r.y:.4f}", f"{r.z:.4f}", f"{r.yaw:.6f}"])
    truth = {
        "camera": {"width_px": cam.width_px, "height_px": cam.height_px, "fx_px": cam.fx_px, "fy_px": cam.fy_px},
        "frames": [{"x_m": f.truth.x, "y_m": f.truth.y, "alt_m": f.truth.z, "yaw_rad": f.truth.yaw,
                    "roll_rad": f.truth.roll, "pitch_rad": f.truth.pitch} for f in frames],
        "obstacles": [{"name": o.name, "polygon_m": o.polygon_m} for o in scenario.world.obstacles],
        "robots": [{"marker_id": m.marker_id, "x_m": m.x, "y_m": m.y, "yaw_rad": m.yaw} for m in robot_marks(scenario)],
    }
    (out / "truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    return len(frames)
