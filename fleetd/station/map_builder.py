"""`MapBuilder`: the global map from drone frames, one frame at a time (component, no I/O).

For each frame:

1. **Prior.** With a pose (the drone's telemetry at capture), the frame's place on the
   ground follows from the camera model (`fleetd.perception.camera_model`); without one, the
   previous frame's place is the prior (frames of a recorded flight in order).
2. **Working image.** The frame is resized to about the mosaic's resolution.
3. **Registration (S1).** The mosaic is rendered through the prior into the working
   image's geometry and the frame registered against that view, with the rotation and
   scale restricted around the prior: Fourier–Mellin, cross-checked by ORB features with
   RANSAC and falling back on them when its peak is weak (``mapping.registration =
   "robust"``, `fleetd.mapping.feature_registration`), or Fourier–Mellin alone.  The
   result corrects the prior.  A frame that overlaps the mosaic too little is placed by its pose alone ("seeded"); one whose
   registration fails, or corrects the prior by more than ``max_correction_m``, is
   rejected and counted, never blended.
4. **Robots.** ArUco markers are detected in the full-resolution frame and located in the
   world through the corrected placement; their discs are cut out of the frame's weight.
5. **Blend (S2)** into the tiled mosaic, and update the georeference fit.

The georeference has two parts.  The fit (`fleetd.mapping.georeference`) takes the mosaic's
plane to the *survey* frame: the world as the drone's telemetry sees it (its GNSS offset,
its compass error).  The *tie* takes the survey frame to the world the robots localise in:
S5's answer of the leader's SLAM map against this map (`fleetd.mapping.map_tie`), rotation,
scale and shift; the identity until one is set (`set_tie`).  Priors are in the survey frame
(telemetry), everything the builder gives out (placements, fixes, layers) in the world.

`layers` derives obstacles (S3: colour model, contours, Douglas–Peucker) and the inflated
occupancy grid from the current mosaic.

Frames: a homography "A -> B" maps A's pixel (or metric) coordinates to B's.  ``plane``
is the mosaic's own metric plane; ``survey`` is ENU metres as the drone's telemetry has
them, ``world`` the robots' ENU metres; ``plane -> world`` (`plane_to_world`) is the
georeference, the tie after the fit.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Sequence

import cv2
import numpy as np

from fleetd.config import MappingConfig
from fleetd.perception.camera_model import CameraModel, CameraPose, ground_homography
from fleetd.mapping.frame import Frame
from fleetd.mapping.douglas_peucker import simplify_closed
from fleetd.mapping.feature_registration import register_robust
from fleetd.mapping.georeference import GeoreferenceFit, Rigid2D
from fleetd.mapping.map_matching import Similarity2D
from fleetd.mapping.mosaic import Mosaic, MosaicGrid
from fleetd.mapping.occupancy import OccupancyGrid, build_occupancy, rasterise, FREE, OCCUPIED, UNKNOWN
from fleetd.mapping.registration import RegistrationFailed, register
from fleetd.perception.markers import RobotFix, detect_markers, locate, robot_mask
from fleetd.perception.obstacles import contours_px, obstacle_mask, polygon_area

SEEN_WEIGHT = 0.05        # a mosaic pixel with less accumulated weight counts as not seen


@dataclass(frozen=True)
class FramePlacement:
    """What became of one frame."""

    seq: int
    stamp_s: float
    status: str                            # "seeded", "registered" or "rejected"
    reason: str = ""
    confidence: float = 0.0
    correction_m: float = 0.0              # how far registration moved the prior (frame centre)
    image_to_world: np.ndarray | None = None   # 3x3, full-resolution pixel -> world (x, y), as georeferenced then
    image_to_plane: np.ndarray | None = None   # 3x3, full-resolution pixel -> the mosaic's plane
    fixes: tuple[RobotFix, ...] = ()


@dataclass(frozen=True)
class MapLayers:
    """The map as of ``stamp_s``: the mosaic image and its georeference, obstacles, occupancy."""

    stamp_s: float
    res_m: float
    image: np.ndarray                      # BGR uint8, north-up (up to the georeference's small rotation)
    seen: np.ndarray                       # bool, same size
    px_to_world: np.ndarray                # 3x3: image pixel (u, v, 1) -> world (x, y, 1)
    obstacles_m: tuple[np.ndarray, ...]    # polygons, world metres
    occupancy: OccupancyGrid | None
    tie: Similarity2D = Similarity2D()     # survey -> world, as applied to the above

    def mosaic_bgra(self) -> np.ndarray:
        """The mosaic with an alpha channel: opaque where seen, transparent elsewhere."""
        return np.dstack([self.image, np.where(self.seen, 255, 0).astype(np.uint8)])

    def extent_m(self) -> tuple[float, float, float, float]:
        """x_min, y_min, x_max, y_max of the mosaic image in the world."""
        return _extent(self.seen.shape, self.px_to_world)

    def obstacle_grid(self, box_m: tuple[float, float, float, float], res_m: float) -> OccupancyGrid:
        """The obstacles, not inflated, over ``box_m`` (x0, y0, x1, y1, world metres) at ``res_m``:
        occupied inside a polygon, free where the mosaic has seen, unknown elsewhere (S5's global map)."""
        x0, y0, x1, y1 = box_m
        rows, cols = max(1, int(math.ceil((y1 - y0) / res_m))), max(1, int(math.ceil((x1 - x0) / res_m)))
        cell_to_world = np.array([[res_m, 0.0, x0 + res_m / 2], [0.0, res_m, y0 + res_m / 2], [0.0, 0.0, 1.0]])
        cell_to_px = np.linalg.inv(self.px_to_world) @ cell_to_world
        seen = cv2.warpAffine(self.seen.astype(np.uint8), cell_to_px[:2], (cols, rows),
                              flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_CONSTANT,
                              borderValue=0) > 0
        cells = np.full((rows, cols), UNKNOWN, np.int8)
        cells[seen] = FREE
        cells[rasterise((rows, cols), res_m, x0, y0, list(self.obstacles_m)) > 0] = OCCUPIED
        return OccupancyGrid(res_m, x0, y0, cells)

    def obstacle_records(self) -> list[dict]:
        """The obstacles as ``{"id", "polygon_m", "area_m2"}`` (millimetre rounding), for JSON."""
        return [{"id": k, "polygon_m": [(round(float(x), 3), round(float(y), 3)) for x, y in p],
                 "area_m2": round(polygon_area(p), 3)} for k, p in enumerate(self.obstacles_m)]


def _extent(shape: tuple[int, int], px_to_world: np.ndarray) -> tuple[float, float, float, float]:
    h, w = shape
    c = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], float) @ px_to_world.T
    return float(c[:, 0].min()), float(c[:, 1].min()), float(c[:, 0].max()), float(c[:, 1].max())


@dataclass
class MapStats:
    frames: int = 0
    seeded: int = 0
    registered: int = 0
    rejected: Counter = field(default_factory=Counter)
    markers_seen: int = 0

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())


class _Unmappable(Exception):
    def __init__(self, reason: str, why: str):
        super().__init__(why)
        self.reason, self.why = reason, why


@dataclass(frozen=True)
class _Prior:
    frame_to_px: np.ndarray                 # full-resolution pixel -> mosaic pixel, as the prior places it
    scale: float                            # the working image's size relative to the frame
    frame_to_world: np.ndarray | None       # where telemetry alone puts the frame (posed frames)


def _scale_matrix(k: float) -> np.ndarray:
    """Pixel (centre convention) of an image resized by ``k`` -> pixel of the original."""
    return np.array([[1.0 / k, 0.0, 0.5 / k - 0.5], [0.0, 1.0 / k, 0.5 / k - 0.5], [0.0, 0.0, 1.0]])


def _apply(h: np.ndarray, x: float, y: float) -> tuple[float, float]:
    p = h @ np.array([x, y, 1.0])
    return float(p[0] / p[2]), float(p[1] / p[2])


def _fade_out(gray: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """``gray`` where ``keep`` is 1, its mean elsewhere, with a soft (3 px) edge between: a hard edge
    would add spectral energy of its own to the registration."""
    soft = cv2.GaussianBlur(keep, (0, 0), 1.5) * keep
    mean = float((gray * keep).sum() / max(keep.sum(), 1.0))
    return gray * soft + mean * (1.0 - soft)


def _heading(h: np.ndarray, cx: float, cy: float) -> float:
    """ENU heading of the image's "up" direction at (cx, cy) under a homography into a metric frame."""
    x0, y0 = _apply(h, cx, cy)
    x1, y1 = _apply(h, cx, cy - 10.0)
    return math.atan2(y1 - y0, x1 - x0)


class MapBuilder:
    def __init__(self, cfg: MappingConfig, bounds_m: tuple[float, float, float, float],
                 camera: CameraModel | None = None, unposed_m_per_px: float | None = None):
        """``bounds_m`` (x0, y0, x1, y1) anchors the grid and bounds the occupancy grid (it grows with
        coverage); ``camera`` is for frames that carry no intrinsics; ``unposed_m_per_px`` is the
        ground size of a pixel of frames without a pose (default: the mosaic's resolution)."""
        self.cfg = cfg
        self.bounds_m = bounds_m
        self.grid = MosaicGrid(cfg.res_m, bounds_m[0], bounds_m[3])
        self.mosaic = Mosaic(self.grid, cfg.tile_px, cfg.max_weight, cfg.max_hot_tiles)
        self.camera = camera
        self.unposed_m_per_px = unposed_m_per_px or cfg.res_m
        self.fit = GeoreferenceFit()
        self.georef = Rigid2D()              # plane -> survey (telemetry's world)
        self.tie = Similarity2D()            # survey -> world (S5)
        self.stats = MapStats()
        self._prev_work_to_px: np.ndarray | None = None   # placement of the last unposed frame
        # Variance of the mosaic's placement against the world where the newest frame is (m², rad²).
        self._chain_var = cfg.pose_std_m ** 2
        self._chain_var_yaw = math.radians(cfg.yaw_std_deg) ** 2

    # -- georeference ----------------------------------------------------------------------
    def plane_to_world(self) -> np.ndarray:
        """3x3: the mosaic's plane (metres) -> world (ENU metres), the tie after the fit."""
        return self.tie.matrix() @ self.georef.matrix()

    def set_tie(self, tie: Similarity2D) -> None:
        """The survey -> world transform from now on (S5's answer); the next layers use it."""
        self.tie = tie

    # -- keeping (the station survives its restart) -----------------------------------------
    def state(self) -> dict:
        """What the builder knows besides the mosaic's tiles, as JSON-able values: the grid it was built
        on, the georeference fit and the tie, the placement chain's variances, the counts."""
        prev = self._prev_work_to_px
        return {"res_m": self.cfg.res_m, "tile_px": self.mosaic.tile_px, "anchor_m": [self.grid.x_ref, self.grid.y_ref],
                "frames_blended": self.mosaic.frames_blended,
                "fit": [self.fit.sum_dx, self.fit.sum_dy, self.fit.count],
                "georef": [self.georef.theta_rad, self.georef.tx_m, self.georef.ty_m],
                "tie": [self.tie.theta_rad, self.tie.tx_m, self.tie.ty_m, self.tie.scale],
                "chain_var": [self._chain_var, self._chain_var_yaw],
                "prev_work_to_px": None if prev is None else prev.tolist(),
                "stats": {"frames": self.stats.frames, "seeded": self.stats.seeded, "registered": self.stats.registered,
                          "rejected": dict(self.stats.rejected), "markers_seen": self.stats.markers_seen}}

    def restore(self, state: dict, tiles: dict[tuple[int, int], bytes]) -> None:
        """Take back a `state` and the mosaic's tiles (``Mosaic.tile_png``).  Raises ValueError, and
        keeps what it had, when they were built on another grid (``mapping.res_m``, ``tile_px``, the
        world's corner) or do not read back."""
        try:
            grid = (float(state["res_m"]), int(state["tile_px"]), tuple(float(v) for v in state["anchor_m"]))
            if grid != (self.cfg.res_m, self.mosaic.tile_px, (self.grid.x_ref, self.grid.y_ref)):
                raise ValueError(f"the kept mosaic was built at {grid[0]} m/px, {grid[1]} px tiles, corner {grid[2]}; "
                                 f"this station maps at {self.cfg.res_m} m/px, {self.mosaic.tile_px} px tiles, "
                                 f"corner {(self.grid.x_ref, self.grid.y_ref)}")
            mosaic = Mosaic(self.grid, self.mosaic.tile_px, self.cfg.max_weight, self.cfg.max_hot_tiles)
            for key, png in tiles.items():
                mosaic.load_tile(key, png)
            mosaic.frames_blended = int(state["frames_blended"])
            dx, dy, n = state["fit"]
            fit = GeoreferenceFit(float(dx), float(dy), int(n))
            georef = Rigid2D(*(float(v) for v in state["georef"]))
            tie = Similarity2D(*(float(v) for v in state["tie"]))
            chain_var, chain_var_yaw = (float(v) for v in state["chain_var"])
            prev = state["prev_work_to_px"]
            prev = None if prev is None else np.array(prev, float).reshape(3, 3)
            st = state["stats"]
            stats = MapStats(int(st["frames"]), int(st["seeded"]), int(st["registered"]),
                             Counter({str(k): int(v) for k, v in st["rejected"].items()}), int(st["markers_seen"]))
        except (KeyError, TypeError, AttributeError) as exc:
            raise ValueError(f"the kept map state does not read back: {exc!r}") from exc
        self.mosaic, self.fit, self.georef, self.tie, self.stats = mosaic, fit, georef, tie, stats
        self._chain_var, self._chain_var_yaw, self._prev_work_to_px = chain_var, chain_var_yaw, prev

    # -- frames --------------------------------------------------------------------------
    def add_frame(self, frame: Frame, robots_xy: Sequence[tuple[float, float]] = ()) -> FramePlacement:
        """Place, register and blend one frame.  ``robots_xy`` are where the robots are believed to be
        (world metres, e.g. their own reports): they move, so their discs are kept out of both the
        registration and the mosaic even when their markers are not detected."""
        self.stats.frames += 1
        img = frame.image
        if img is None or img.ndim != 3 or img.shape[0] < 32 or img.shape[1] < 32:
            return self._reject(frame, "image_too_small", "frame smaller than 32x32 or not colour")
        try:
            prior = self._prior(frame)
        except _Unmappable as exc:
            return self._reject(frame, exc.reason, exc.why)
        k = prior.scale
        work = cv2.resize(img, None, fx=k, fy=k, interpolation=cv2.INTER_AREA) if k < 0.999 else img
        wh, ww = work.shape[:2]
        work_to_frame = _scale_matrix(work.shape[1] / img.shape[1])
        predicted = prior.frame_to_px @ work_to_frame
        centre = ((ww - 1) / 2.0, (wh - 1) / 2.0)
        sightings = detect_markers(img)
        mask = self._robot_mask((wh, ww), sightings, ww / img.shape[1], robots_xy, predicted)
        view, weight = self.mosaic.view(predicted, (ww, wh))
        overlap = float((weight > SEEN_WEIGHT).mean())
        status, confidence, placed, moved = "seeded", 0.0, predicted, 0.0
        if overlap >= self.cfg.min_overlap:
            try:
                placed, confidence = self._register(view, weight, work, mask, predicted, frame.has_pose)
            except RegistrationFailed as exc:
                return self._reject(frame, "registration_failed", str(exc))
            status = "registered"
            moved = math.dist(_apply(placed, *centre), _apply(predicted, *centre)) * self.cfg.res_m
            if frame.has_pose:   # unposed, the prior is only the last frame: any move is believed
                if moved > self.cfg.max_correction_m:
                    return self._reject(frame, "correction_too_large", f"registration moves the frame {moved:.2f} m "
                                                                       f"from its pose (max {self.cfg.max_correction_m} m)")
                placed = self._pull_toward_pose(placed, predicted, centre)
        elif frame.has_pose:
            self._chain_var, self._chain_var_yaw = self.cfg.pose_std_m ** 2, math.radians(self.cfg.yaw_std_deg) ** 2
        elif self._prev_work_to_px is not None:
            return self._reject(frame, "no_overlap", f"an unposed frame overlaps the mosaic by {overlap:.0%}")
        self.mosaic.blend(work, placed, mask)
        px_to_plane = self.grid.px_to_plane()
        if prior.frame_to_world is not None:
            self.fit.add(_apply(px_to_plane @ placed, *centre), _apply(prior.frame_to_world @ work_to_frame, *centre))
            self.georef = self.fit.transform()
        else:
            self._prev_work_to_px = placed
        image_to_plane = px_to_plane @ placed @ np.linalg.inv(work_to_frame)
        image_to_world = self.plane_to_world() @ image_to_plane
        # How well this frame is placed: the filter's variance, and its heading error acting at a lever arm.
        placement_std = math.sqrt(self._chain_var) if frame.has_pose else self.cfg.pose_std_m
        rotation_std = math.sqrt(self._chain_var_yaw + self.cfg.attitude_std_rad ** 2)
        centre_world = _apply(image_to_world, (img.shape[1] - 1) / 2.0, (img.shape[0] - 1) / 2.0)
        fixes = tuple(locate(s, image_to_world, placement_std, centre_world, rotation_std) for s in sightings)
        self.stats.markers_seen += len(fixes)
        if status == "registered":
            self.stats.registered += 1
        else:
            self.stats.seeded += 1
        return FramePlacement(frame.seq, frame.stamp_s, status, "", confidence, moved, image_to_world, image_to_plane,
                              fixes)

    def _reject(self, frame: Frame, reason: str, why: str) -> FramePlacement:
        self.stats.rejected[reason] += 1
        return FramePlacement(frame.seq, frame.stamp_s, "rejected", f"{reason}: {why}")

    def _prior(self, frame: Frame) -> _Prior:
        """Where the frame goes before registration: from its pose, or after the previous frame (unposed)."""
        h_img, w_img = frame.image.shape[:2]
        if not frame.has_pose:
            k = min(1.0, self.unposed_m_per_px / self.cfg.res_m)
            if self._prev_work_to_px is not None:
                return _Prior(self._prev_work_to_px @ np.linalg.inv(_scale_matrix(k)), k, None)
            # The first unposed frame: centred on the plane's origin, image up = north.
            s = self.unposed_m_per_px
            img_to_plane = np.array([[s, 0.0, -s * (w_img - 1) / 2], [0.0, -s, s * (h_img - 1) / 2], [0.0, 0.0, 1.0]])
            return _Prior(self.grid.plane_to_px() @ img_to_plane, k, None)
        if frame.alt_m <= 1.0:
            raise _Unmappable("too_low", f"altitude {frame.alt_m:.2f} m is too low to map from (on the ground?)")
        limit = math.radians(self.cfg.max_tilt_deg)
        if abs(frame.roll_rad) > limit or abs(frame.pitch_rad) > limit:
            raise _Unmappable("tilted", f"roll {math.degrees(frame.roll_rad):.1f}°, pitch "
                                        f"{math.degrees(frame.pitch_rad):.1f}°: beyond {self.cfg.max_tilt_deg:g}° of nadir")
        cam = frame.camera or self.camera or CameraModel(w_img, h_img)
        if (cam.width_px, cam.height_px) != (w_img, h_img):
            sx, sy = w_img / cam.width_px, h_img / cam.height_px
            cam = CameraModel(w_img, h_img, cam.fx_px * sx, cam.fy_px * sy, (cam.cx + 0.5) * sx - 0.5,
                              (cam.cy + 0.5) * sy - 0.5)
        pose = CameraPose(frame.x_m, frame.y_m, frame.alt_m, frame.yaw_rad, frame.roll_rad, frame.pitch_rad)
        img_to_world = np.linalg.inv(ground_homography(cam, pose))
        k = min(1.0, cam.ground_sample_m(frame.alt_m) / self.cfg.res_m)
        return _Prior(self.grid.plane_to_px() @ self.georef.inverse_matrix() @ img_to_world, k, img_to_world)

    def _robot_mask(self, shape: tuple[int, int], sightings: list, scale: float, robots_xy: Sequence[tuple[float, float]],
                    predicted: np.ndarray) -> np.ndarray | None:
        """0/1 mask of the working image without the robots: around detected markers and believed positions."""
        if not sightings and not robots_xy:
            return None
        mask = robot_mask(shape, sightings, scale, self.cfg.robot_mask_sides)
        if robots_xy:
            work_to_world = self.plane_to_world() @ self.grid.px_to_plane() @ predicted
            world_to_work = np.linalg.inv(work_to_world)
            cx, cy = (shape[1] - 1) / 2.0, (shape[0] - 1) / 2.0
            gsd = math.dist(_apply(work_to_world, cx, cy), _apply(work_to_world, cx + 1.0, cy))
            r_px = int(math.ceil((self.cfg.robot_radius_m + self.cfg.robot_margin_m) / gsd))
            for x, y in robots_xy:
                u, v = _apply(world_to_work, x, y)
                if -r_px <= u <= shape[1] + r_px and -r_px <= v <= shape[0] + r_px:
                    cv2.circle(mask, (int(round(u)), int(round(v))), r_px, 0.0, -1)
        return mask

    def _register(self, view: np.ndarray, weight: np.ndarray, work: np.ndarray, mask: np.ndarray | None,
                  predicted: np.ndarray, posed: bool) -> tuple[np.ndarray, float]:
        """Correct the predicted placement by registering the working image against the mosaic's view."""
        a = cv2.cvtColor(view.astype(np.float32), cv2.COLOR_BGR2GRAY)
        seen = weight > SEEN_WEIGHT
        a = _fade_out(a, seen.astype(np.float32))
        if mask is not None and (mask > 0.5).any():
            # robots (in this frame, moving) must not pull the registration: fade them out
            work = _fade_out(cv2.cvtColor(work, cv2.COLOR_BGR2GRAY).astype(np.float32), mask)
        tol_rot = self.cfg.rotation_tol_deg if posed else 3 * self.cfg.rotation_tol_deg
        tol_scale = self.cfg.scale_tol if posed else 2 * self.cfg.scale_tol
        prior = dict(rotation_prior_deg=0.0, rotation_tol_deg=tol_rot, scale_prior=1.0, scale_tol=tol_scale,
                     min_confidence=self.cfg.min_confidence)
        if self.cfg.registration == "robust":   # a working image is small: 1000 keypoints cover it
            s = register_robust(a, work, features=1000, **prior)
        else:
            s = register(a, work, **prior)
        h, w = a.shape
        m = np.vstack([s.matrix(((w - 1) / 2.0, (h - 1) / 2.0)), [0.0, 0.0, 1.0]])
        # The frame shows the view's content moved by m: a working pixel q shows what the view has at m^-1 q.
        return predicted @ np.linalg.inv(m), s.confidence

    def _pull_toward_pose(self, placed: np.ndarray, predicted: np.ndarray, centre: tuple[float, float]) -> np.ndarray:
        """Blend the registered placement with the pose prior, as a scalar Kalman filter per axis.

        Registering against the mosaic ties a frame to its neighbours, but small errors add up along
        a strip like a random walk (variance ``registration_std_px²`` per frame); the telemetry is
        noisier per frame (``pose_std_m``, ``yaw_std_deg``) but does not drift.  The gain weighs the
        two, so the mosaic's error stays bounded and frames still join seamlessly."""
        cfg = self.cfg
        q = (cfg.registration_std_px * cfg.res_m) ** 2
        var = self._chain_var + q
        gain = var / (var + cfg.pose_std_m ** 2)
        self._chain_var = (1.0 - gain) * var
        q_yaw = math.radians(cfg.registration_std_deg) ** 2
        var_yaw = self._chain_var_yaw + q_yaw
        gain_yaw = var_yaw / (var_yaw + math.radians(cfg.yaw_std_deg) ** 2)
        self._chain_var_yaw = (1.0 - gain_yaw) * var_yaw
        to_plane, from_plane = self.grid.px_to_plane(), self.grid.plane_to_px()
        c_reg, c_pose = _apply(to_plane @ placed, *centre), _apply(to_plane @ predicted, *centre)
        d_yaw = math.remainder(_heading(to_plane @ predicted, *centre) - _heading(to_plane @ placed, *centre), math.tau)
        a = gain_yaw * d_yaw
        c, s = math.cos(a), math.sin(a)
        tx = c_reg[0] + gain * (c_pose[0] - c_reg[0])
        ty = c_reg[1] + gain * (c_pose[1] - c_reg[1])
        # rotate by a about the registered centre, then move that centre toward the pose's
        nudge = np.array([[c, -s, tx - (c * c_reg[0] - s * c_reg[1])], [s, c, ty - (s * c_reg[0] + c * c_reg[1])],
                          [0.0, 0.0, 1.0]])
        return from_plane @ nudge @ to_plane @ placed

    # -- layers --------------------------------------------------------------------------
    def layers(self, stamp_s: float) -> MapLayers | None:
        """Obstacles and occupancy from the current mosaic (None before the first frame)."""
        got = self.mosaic.image()
        if got is None:
            return None
        image, weight, (u0, v0) = got
        seen = weight > SEEN_WEIGHT
        res = self.cfg.res_m
        shift = np.array([[1.0, 0.0, u0], [0.0, 1.0, v0], [0.0, 0.0, 1.0]])
        px_to_world = self.plane_to_world() @ self.grid.px_to_plane() @ shift
        mask = obstacle_mask(image, seen, res, self.cfg.obstacles.params())
        tol_px = self.cfg.simplify_tol_m / res
        polygons = []
        for c in contours_px(mask):
            ring = simplify_closed(c, tol_px)
            if len(ring) < 3:
                continue
            world = (np.column_stack([ring, np.ones(len(ring))]) @ px_to_world.T)[:, :2]
            if polygon_area(world) >= max(self.cfg.obstacles.min_area_m2, 1e-6):
                polygons.append(world)
        occupancy = self._occupancy(seen, px_to_world, polygons)
        return MapLayers(stamp_s, res, image, seen, px_to_world, tuple(polygons), occupancy, self.tie)

    def _occupancy(self, seen: np.ndarray, px_to_world: np.ndarray, polygons: list[np.ndarray]) -> OccupancyGrid:
        occ = self.cfg.occupancy
        ex0, ey0, ex1, ey1 = _extent(seen.shape, px_to_world)
        bx0, by0, bx1, by1 = self.bounds_m
        x0 = math.floor(min(bx0, ex0) / occ.res_m) * occ.res_m
        y0 = math.floor(min(by0, ey0) / occ.res_m) * occ.res_m
        x1 = math.ceil(max(bx1, ex1) / occ.res_m) * occ.res_m
        y1 = math.ceil(max(by1, ey1) / occ.res_m) * occ.res_m
        rows, cols = int(round((y1 - y0) / occ.res_m)), int(round((x1 - x0) / occ.res_m))
        # Cell (i, j) centre -> mosaic image pixel; the seen share of each cell, by area.
        r = occ.res_m
        cell_to_world = np.array([[r, 0.0, x0 + r / 2], [0.0, r, y0 + r / 2], [0.0, 0.0, 1.0]])
        cell_to_px = np.linalg.inv(px_to_world) @ cell_to_world
        k = max(1, int(round(r / self.cfg.res_m)))
        share = cv2.blur(seen.astype(np.float32), (k, k))
        seen_cells = cv2.warpAffine(share, cell_to_px[:2], (cols, rows), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                    borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        return build_occupancy((x0, y0, x1, y1), r, polygons, seen_cells >= occ.seen_fraction, occ.inflate_m)
