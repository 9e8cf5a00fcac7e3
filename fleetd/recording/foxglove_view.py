"""The station's picture in Foxglove's own schemas (`foxglove-sdk`'s typed messages).

Foxglove's 3D panel shows these with no layout of ours: robots and the drone as frames on
``/tf`` under ``world`` (ENU metres; the ground at z = 0), the robots' lidar scans
in its own frame, the leader's route and the goals, the obstacles the station knows, the
planning grid's occupancy, and the event log as ``foxglove.Log``.  Camera frames and the
mosaic are ``foxglove.CompressedImage`` (the Image panel).

Every function here is pure: plain values in, a Foxglove message out.  The recorder calls
them on its writer thread, so the control loop pays only for copying the values.
"""
from __future__ import annotations

import math

import numpy as np
from foxglove import messages as fg

WORLD = "world"
TOPICS = {
    "tf": "/tf", "route": "/map/route", "obstacles": "/map/obstacles", "occupancy": "/map/occupancy",
    "mosaic": "/map/mosaic", "log": "/events/log",
}


def robot_scan_topic(robot_id: str) -> str:
    return f"/robots/{robot_id}/scan"


def camera_topic(drone_id: str) -> str:
    return f"/drone/{drone_id}/camera"


def stamp(t_s: float) -> fg.Timestamp:
    sec = math.floor(t_s)
    return fg.Timestamp(sec=max(0, int(sec)), nsec=min(999_999_999, max(0, int(round((t_s - sec) * 1e9)))))


def _yaw(yaw_rad: float) -> fg.Quaternion:
    return fg.Quaternion(x=0.0, y=0.0, z=math.sin(yaw_rad / 2), w=math.cos(yaw_rad / 2))


def transforms(t_s: float, frames: list[tuple[str, float, float, float, float]]) -> fg.FrameTransforms:
    """``frames``: (child frame, x m, y m, z m, yaw rad) in ``world``."""
    ts = stamp(t_s)
    return fg.FrameTransforms(transforms=[
        fg.FrameTransform(timestamp=ts, parent_frame_id=WORLD, child_frame_id=name,
                          translation=fg.Vector3(x=x, y=y, z=z), rotation=_yaw(yaw))
        for name, x, y, z, yaw in frames])


def laser_scan(t_s: float, robot_id: str, angle_min: float, increment: float, ranges: list[float]) -> fg.LaserScan:
    """A scan in the robot's frame (the beams with no return, +inf, left as they are)."""
    n = len(ranges)
    return fg.LaserScan(timestamp=stamp(t_s), frame_id=robot_id,
                        pose=fg.Pose(position=fg.Vector3(x=0.0, y=0.0, z=0.0), orientation=_yaw(0.0)),
                        start_angle=angle_min, end_angle=angle_min + increment * max(n - 1, 0),
                        ranges=ranges, intensities=[])


def _line(points: list[tuple[float, float]], kind: fg.LinePrimitiveLineType, rgba: tuple, z: float = 0.05,
          width: float = 0.08) -> fg.LinePrimitive:
    return fg.LinePrimitive(type=kind, pose=fg.Pose(position=fg.Vector3(x=0.0, y=0.0, z=z), orientation=_yaw(0.0)),
                            thickness=width, scale_invariant=False,
                            points=[fg.Point3(x=float(x), y=float(y), z=0.0) for x, y in points],
                            color=fg.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]))


def route_scene(t_s: float, start: tuple[float, float] | None, waypoints: list[tuple[float, float]],
                goals: list[tuple[float, float]]) -> fg.SceneUpdate:
    """The leader's route (a line from its position through the waypoints) and the goals (spheres)."""
    ts = stamp(t_s)
    pts = ([start] if start is not None else []) + list(waypoints)
    lines = [_line(pts, fg.LinePrimitiveLineType.LineStrip, (0.1, 0.5, 1.0, 1.0))] if len(pts) >= 2 else []
    spheres = [fg.SpherePrimitive(pose=fg.Pose(position=fg.Vector3(x=x, y=y, z=0.2), orientation=_yaw(0.0)),
                                  size=fg.Vector3(x=0.4, y=0.4, z=0.4), color=fg.Color(r=1.0, g=0.6, b=0.0, a=1.0))
               for x, y in goals]
    return fg.SceneUpdate(entities=[
        fg.SceneEntity(timestamp=ts, frame_id=WORLD, id="route", lines=lines),
        fg.SceneEntity(timestamp=ts, frame_id=WORLD, id="goals", spheres=spheres)])


def obstacles_scene(t_s: float, polygons: list[np.ndarray], prior: list[np.ndarray]) -> fg.SceneUpdate:
    """The obstacles the station knows: its config's (grey) and the drone map's (red), as outlines."""
    ts = stamp(t_s)
    lines = ([_line([tuple(p) for p in poly], fg.LinePrimitiveLineType.LineLoop, (0.5, 0.5, 0.5, 1.0))
              for poly in prior] +
             [_line([tuple(p) for p in poly], fg.LinePrimitiveLineType.LineLoop, (0.9, 0.1, 0.1, 1.0))
              for poly in polygons])
    return fg.SceneUpdate(entities=[fg.SceneEntity(timestamp=ts, frame_id=WORLD, id="obstacles", lines=lines)])


def occupancy_grid(t_s: float, cells: np.ndarray, res_m: float, x0_m: float, y0_m: float) -> fg.Grid:
    """``cells`` uint8 (rows from ``y0_m`` north, columns from ``x0_m`` east): 0 free, 50 unknown, 100 occupied."""
    rows, cols = cells.shape
    return fg.Grid(timestamp=stamp(t_s), frame_id=WORLD,
                   pose=fg.Pose(position=fg.Vector3(x=x0_m, y=y0_m, z=0.0), orientation=_yaw(0.0)),
                   column_count=cols, cell_size=fg.Vector2(x=res_m, y=res_m), row_stride=cols, cell_stride=1,
                   fields=[fg.PackedElementField(name="occupancy", offset=0, type=fg.PackedElementFieldNumericType.Uint8)],
                   data=np.ascontiguousarray(cells, np.uint8).tobytes())


def compressed_image(t_s: float, frame_id: str, jpeg: bytes) -> fg.CompressedImage:
    return fg.CompressedImage(timestamp=stamp(t_s), frame_id=frame_id, data=jpeg, format="jpeg")


LEVELS = {"info": fg.LogLevel.Info, "warning": fg.LogLevel.Warning}


def log(t_s: float, level: str, kind: str, summary: str) -> fg.Log:
    return fg.Log(timestamp=stamp(t_s), level=LEVELS.get(level, fg.LogLevel.Info), message=summary,
                  name=f"fleetd.{kind}", file="", line=0)
