"""The live map's throughput: 1280x960 frames of a simulated survey through `MapBuilder` on one core.

Per frame: JPEG-decoded image in, resize, render of the mosaic through the pose prior,
registration, ArUco detection, blending; obstacles and occupancy re-derived every 10 frames
(2 s of a 5 Hz camera), registration cross-checked by features (the default), and by
Fourier–Mellin alone.  Target: keep up with a 5 Hz camera.  Reference, same run: the
registration alone on the same working-size images (its share of the frame's time).
"""
from __future__ import annotations

import time

import cv2
import numpy as np

from fleetd.config import MappingConfig
from fleetd.mapping.frame import Frame
from fleetd.station.map_builder import MapBuilder
from fleetd.mapping.registration import register
from sim_backends.cli.survey_frames import PoseNoise, survey_frames
from sim_backends.config.scenario import load_scenario


def _build(sc, frames, cam, registration: str) -> tuple[float, list[float], MapBuilder]:
    """Frames per second through a fresh builder, and the layers' times (s)."""
    builder = MapBuilder(MappingConfig(pose_std_m=0.3, yaw_std_deg=0.5, registration=registration),
                         sc.world.bounds_m, cam)
    t0 = time.perf_counter()
    layers_s = []
    for k, f in enumerate(frames):
        r = f.reported
        builder.add_frame(Frame(k * 0.2, f.image, r.x, r.y, r.z, r.yaw, seq=k, camera=cam))
        if k % 10 == 9:
            t = time.perf_counter()
            builder.layers(k * 0.2)
            layers_s.append(time.perf_counter() - t)
    return len(frames) / (time.perf_counter() - t0), layers_s, builder


def run() -> list[dict]:
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        sc = load_scenario("default")
        frames, cam = survey_frames(sc, 30.0, np.random.default_rng(2), PoseNoise())
        fps, layers_s, builder = _build(sc, frames, cam, "robust")
        fps_fm, _, _ = _build(sc, frames, cam, "fourier_mellin")
        k = min(1.0, cam.ground_sample_m(30.0) / builder.cfg.res_m)
        small = [cv2.resize(f.image, None, fx=k, fy=k, interpolation=cv2.INTER_AREA) for f in frames]
        t0 = time.perf_counter()
        for a, b in zip(small[:-1], small[1:]):
            try:
                register(a, b, rotation_prior_deg=0.0, rotation_tol_deg=5.0, scale_prior=1.0, scale_tol=0.06)
            except Exception:
                pass
        reg_s = (time.perf_counter() - t0) / (len(small) - 1)
    finally:
        cv2.setNumThreads(threads)
    return [
        {"key": "robust", "figure": f"map builder, 1280x960 survey frames ({len(frames)}, 30 m, 0.1 m/px) incl. layers every 10",
         "value": round(fps, 1), "unit": "frames/s", "target": ">= 5",
         "reference": "registration alone per frame (ms)", "reference_value": round(reg_s * 1000, 1),
         "ratio": round(reg_s * fps, 3)},
        {"key": "fourier_mellin", "figure": "the same, registration by Fourier-Mellin alone (mapping.registration = fourier_mellin)",
         "value": round(fps_fm, 1), "unit": "frames/s", "target": "", "reference": "with the feature cross-check (frames/s)",
         "reference_value": round(fps, 1), "ratio": round(fps_fm / fps, 2)},
        {"key": "layers", "figure": "obstacles + occupancy update over the whole mosaic", "value": round(1000 * float(np.mean(layers_s)), 1),
         "unit": "ms", "target": "", "reference": "one frame of the map builder (ms)",
         "reference_value": round(1000 / fps, 1), "ratio": round(float(np.mean(layers_s)) * fps, 2)},
    ]
