"""``fleetd map ...``: command-line tools for people working with recorded flights.

``fleetd map register A.jpg B.jpg [--rotation-prior-deg R] [--scale-prior S] [--method M]`` prints one
JSON object ``{"rotation_deg", "scale", "dx_px", "dy_px", "confidence"}`` in the
registration convention of `fleetd.mapping.registration` (exit 1 when registration fails,
2 when an image cannot be read).

``fleetd map build FRAMES_DIR [--poses poses.csv] --out DIR`` builds the mosaic, obstacles
and occupancy from a folder of frames (in file-name order), or from a recording's drone frames
(``fleetd map build FILE.mcap --out DIR``: each carries its pose), with a progress bar, and writes
``mosaic.png``, ``occupancy.png``, ``obstacles.json``, ``map.json`` (georeference and grid)
and ``report.md`` / ``report.json`` (frames used and rejected, extent, timings).  Exit 1
when no frame could be placed, 2 on bad input (folder, poses file, config).
"""
from __future__ import annotations

import argparse
import json
import sys


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="fleetd map", description="Map tools for recorded drone frames.")
    sub = ap.add_subparsers(dest="tool", required=True)
    reg = sub.add_parser("register", help="the similarity transform from frame A to frame B")
    reg.add_argument("a")
    reg.add_argument("b")
    reg.add_argument("--rotation-prior-deg", type=float, help="expected rotation (e.g. from the drone's yaw change)")
    reg.add_argument("--rotation-tol-deg", type=float, default=10.0)
    reg.add_argument("--scale-prior", type=float, help="expected scale (e.g. from the altitude change)")
    reg.add_argument("--scale-tol", type=float, default=0.1)
    reg.add_argument("--method", choices=("robust", "fourier_mellin", "features"), default="robust",
                     help="robust (default): Fourier-Mellin cross-checked by ORB features + RANSAC, the "
                          "features as the fallback; or either alone")
    build = sub.add_parser("build", help="mosaic, obstacles and occupancy from a folder of frames, or from a "
                                         "recording's drone frames (FILE.mcap)")
    build.add_argument("frames_dir", help="a folder of images, or a recording (.mcap: its frames carry their poses)")
    build.add_argument("--poses", help="CSV of poses (file,stamp_s,x_m,y_m,alt_m,yaw_rad); default FRAMES_DIR/poses.csv")
    build.add_argument("--out", required=True, help="output folder (created)")
    build.add_argument("--config", help="station config TOML: its [mapping], [map] and [drone.camera] apply")
    build.add_argument("--res-m", type=float, help="mosaic resolution, m per pixel (overrides mapping.res_m)")
    build.add_argument("--fx-px", type=float, help="camera focal length, px (default: the config's drone camera)")
    build.add_argument("--fy-px", type=float, help="default: fx")
    build.add_argument("--m-per-px", type=float,
                       help="ground size of a pixel for frames without poses (default: the mosaic's resolution)")
    build.add_argument("--pose-std-m", type=float, help="1-sigma of the poses' position (overrides mapping.pose_std_m)")
    build.add_argument("--yaw-std-deg", type=float, help="1-sigma of the poses' yaw (overrides mapping.yaw_std_deg)")
    build.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if args.tool == "build":
        from fleetd.cli.map_build import build_map

        return build_map(args)

    import cv2

    from fleetd.mapping.registration import RegistrationFailed, register

    images = []
    for path in (args.a, args.b):
        img = cv2.imread(path, cv2.IMREAD_COLOR)
        if img is None:
            print(f"fleetd map register: cannot read image {path!r}", file=sys.stderr)
            return 2
        images.append(img)
    a, b = images
    if a.shape != b.shape:
        b = cv2.resize(b, (a.shape[1], a.shape[0]), interpolation=cv2.INTER_AREA)
        print(f"fleetd map register: {args.b} resized to {a.shape[1]}x{a.shape[0]} to match {args.a}", file=sys.stderr)
    try:
        from fleetd.mapping.feature_registration import register_features, register_robust

        method = {"robust": register_robust, "fourier_mellin": register, "features": register_features}[args.method]
        s = method(a, b, args.rotation_prior_deg, args.rotation_tol_deg, args.scale_prior, args.scale_tol)
    except RegistrationFailed as exc:
        print(f"fleetd map register: {exc}", file=sys.stderr)
        return 1
    print(json.dumps({"rotation_deg": round(float(s.rotation_deg), 4), "scale": round(float(s.scale), 5),
                      "dx_px": round(float(s.dx_px), 3), "dy_px": round(float(s.dy_px), 3),
                      "confidence": round(float(s.confidence), 3)}))
    return 0
