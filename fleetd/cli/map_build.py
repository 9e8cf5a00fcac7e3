"""``fleetd map build``: the global map from a folder of recorded frames, or from a recording's
drone frames (``FILE.mcap``: `fleetd.frames.recorded`; see `fleetd.cli.map`)."""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from agents.config.loading import ConfigError, load_config, parse_config
from fleetd.config import StationConfig
from fleetd.perception.camera_model import CameraModel
from fleetd.frames.directory import DirectoryFrameSource
from fleetd.runtime.map_service import encode_png
from fleetd.station.map_builder import MapBuilder


def _fail(msg: str) -> int:
    print(f"fleetd map build: {msg}", file=sys.stderr)
    return 2


def _bounds(source: DirectoryFrameSource, fallback: tuple[float, float, float, float]) -> tuple[float, ...]:
    """The area the poses span (with a margin), else the config's map bounds."""
    if not source.poses:
        return fallback
    p = np.array([v[1:4] for v in source.poses.values()])
    margin = float(p[:, 2].max())   # about a footprint at that altitude
    return (float(p[:, 0].min()) - margin, float(p[:, 1].min()) - margin,
            float(p[:, 0].max()) + margin, float(p[:, 1].max()) + margin)


def build_map(args: argparse.Namespace) -> int:
    try:
        cfg = load_config(args.config, StationConfig) if args.config else parse_config({}, StationConfig)
    except ConfigError as exc:
        return _fail(str(exc))
    overrides = {k: v for k, v in (("res_m", args.res_m), ("pose_std_m", args.pose_std_m),
                                   ("yaw_std_deg", args.yaw_std_deg)) if v is not None}
    for k, v in overrides.items():
        if v <= 0:
            return _fail(f"--{k.replace('_', '-')} must be > 0, got {v}")
    mapping = cfg.mapping.model_copy(update=overrides)
    if Path(args.frames_dir).suffix == ".mcap":       # a recording: its frames carry pose and camera
        from fleetd.frames.recorded import RecordingFrameSource

        if not Path(args.frames_dir).is_file():
            return _fail(f"{args.frames_dir}: no such recording")
        try:
            source = RecordingFrameSource(args.frames_dir)
        except ValueError as exc:
            return _fail(str(exc))
        names, camera = source.names, source.camera
    else:
        try:
            source = DirectoryFrameSource(args.frames_dir, args.poses)
        except ValueError as exc:
            return _fail(str(exc))
        names = [f.name for f in source.files]
        first = cv2.imread(str(source.files[0]), cv2.IMREAD_COLOR)
        if first is None:
            return _fail(f"cannot read {source.files[0]}")
        cam_cfg = cfg.drone.camera if cfg.drone is not None else None
        fx = args.fx_px or (cam_cfg.fx_px if cam_cfg else None)
        camera = None
        if fx is not None or source.poses:
            fx = fx or 1000.0
            camera = CameraModel(first.shape[1], first.shape[0], fx, args.fy_px or fx)
    builder = MapBuilder(mapping, _bounds(source, cfg.map.bounds_m), camera, args.m_per_px)

    from tqdm import tqdm

    t0 = time.perf_counter()
    frame_ms = []
    rejected: list[dict] = []
    bar = tqdm(total=len(names), unit="frame", desc="map build", disable=args.no_progress, file=sys.stderr)
    while True:
        t = time.perf_counter()
        frame = source.next_frame()
        if frame is None:
            break
        placement = builder.add_frame(frame)
        frame_ms.append((time.perf_counter() - t) * 1000.0)
        if placement.status == "rejected":
            name = getattr(source, "last_name", None) or names[frame.seq]
            rejected.append({"file": name, "reason": placement.reason})
        bar.update(1)
        bar.set_postfix(placed=builder.stats.seeded + builder.stats.registered, rejected=builder.stats.rejected_total)
    bar.close()
    t_layers = time.perf_counter()
    layers = builder.layers(0.0)
    layers_ms = (time.perf_counter() - t_layers) * 1000.0
    total_s = time.perf_counter() - t0
    if layers is None:
        print("fleetd map build: no frame could be placed", file=sys.stderr)
        return 1

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "mosaic.png").write_bytes(encode_png(layers.mosaic_bgra()))
    (out / "occupancy.png").write_bytes(encode_png(layers.occupancy.to_image()))
    obstacles = layers.obstacle_records()
    (out / "obstacles.json").write_text(json.dumps({"frame": "local ENU, metres", "obstacles": obstacles}, indent=1) + "\n")
    h, w = layers.seen.shape
    extent = list(layers.extent_m())
    occ = layers.occupancy
    (out / "map.json").write_text(json.dumps({
        "mosaic": {"file": "mosaic.png", "width_px": w, "height_px": h, "res_m": layers.res_m,
                   "px_to_world": layers.px_to_world.tolist(), "extent_m": extent,
                   "posed": bool(source.poses), "note": "" if source.poses else "no poses: metres are frame pixels "
                                                                              "times --m-per-px, from the first frame"},
        "occupancy": {"file": "occupancy.png", "res_m": occ.res_m, "x0_m": occ.x0_m, "y0_m": occ.y0_m,
                      "width": occ.shape[1], "height": occ.shape[0], "values_png": {"unknown": 128, "free": 255,
                                                                                     "occupied": 0},
                      "cells": occ.counts(), "inflate_m": mapping.occupancy.inflate_m},
    }, indent=1) + "\n")
    s = builder.stats
    report = {
        "frames": len(names), "placed": s.seeded + s.registered, "registered": s.registered,
        "seeded": s.seeded, "rejected": s.rejected_total, "rejected_by_reason": dict(s.rejected),
        "rejected_files": rejected, "markers_seen": s.markers_seen, "extent_m": extent,
        "area_seen_m2": round(float(layers.seen.sum()) * layers.res_m ** 2, 1), "obstacles": len(obstacles),
        "timings": {"total_s": round(total_s, 3), "frame_ms_mean": round(float(np.mean(frame_ms)), 2),
                    "frame_ms_max": round(float(np.max(frame_ms)), 2), "layers_ms": round(layers_ms, 2)},
        "georef_offset_m": [builder.georef.tx_m, builder.georef.ty_m], "tiles": len(builder.mosaic.tiles),
        "memory_mb": round(builder.mosaic.memory_bytes / 2 ** 20, 1),
    }
    (out / "report.json").write_text(json.dumps(report, indent=1) + "\n")
    lines = [
        f"# Map build: {args.frames_dir}", "",
        f"- frames: {report['frames']}; placed {report['placed']} (registered {s.registered}, by pose alone "
        f"{s.seeded}); rejected {s.rejected_total}" + (f" ({', '.join(f'{k}: {v}' for k, v in s.rejected.items())})"
                                                         if s.rejected else ""),
        f"- extent: x {extent[0]:.1f} .. {extent[2]:.1f} m, y {extent[1]:.1f} .. {extent[3]:.1f} m; "
        f"seen {report['area_seen_m2']} m² at {layers.res_m} m/px ({w} x {h} px, {report['tiles']} tiles, "
        f"{report['memory_mb']} MiB)",
        f"- obstacles: {len(obstacles)}; occupancy {occ.shape[1]} x {occ.shape[0]} cells at {occ.res_m} m "
        f"({occ.counts()['occupied']} occupied, {occ.counts()['free']} free, {occ.counts()['unknown']} unknown)",
        f"- robots' markers seen: {s.markers_seen}",
        f"- timings: {total_s:.2f} s in all; {report['timings']['frame_ms_mean']} ms per frame "
        f"(max {report['timings']['frame_ms_max']}), layers {layers_ms:.0f} ms",
    ]
    if not math.isclose(builder.georef.tx_m, 0.0) or not math.isclose(builder.georef.ty_m, 0.0):
        lines.append(f"- georeference: the telemetry fit moved the mosaic by ({builder.georef.tx_m:.2f}, "
                     f"{builder.georef.ty_m:.2f}) m")
    for r in rejected:
        lines.append(f"- rejected {r['file']}: {r['reason']}")
    (out / "report.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[2:]))
    return 0
