"""`MapService`: the global map built live from the drone's frame stream (runtime).

A thread takes frames from a `FrameSource` (the bus by default: the drone's companion
computer, or the simulated camera), feeds them to the `MapBuilder` and hands each frame's
robot fixes to a callback (the station publishes them to the agents).  Every
``layers_period_s`` of frame time it re-derives obstacles and occupancy; the API reads the
newest `MapLayers`, which are immutable, so readers never wait for a frame.  After a
re-derivation, when ``mapping.tie.period_s`` has passed, `tie_to_slam` matches the leader's
SLAM map on it (S5) and ties the map to the robots' world from the next layers on.

With a `MissionStore`, the map outlives the process: after each re-derivation (at most every
``KEEP_PERIOD_S`` of wall time) the tiles blended into since the last save and the builder's
state are written to it, and a new service starts from what it kept.

The frame source keeps only the newest few frames: when the machine is slower than the
camera, or the camera faster than ``max_frame_hz``, old frames are skipped rather than
queued (the map stays current and the station keeps its CPU for the fleet).
"""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Callable

import cv2
import numpy as np

from fleetd.config import StationConfig
from fleetd.perception.camera_model import CameraModel
from fleetd.frames import Frame, FrameSource
from fleetd.mapping.map_tie import MapTie, TieOutcome
from fleetd.mapping.occupancy import OccupancyGrid
from fleetd.runtime.mission_store import MissionStore
from fleetd.slam.graph_slam import MapSnapshot
from fleetd.station.map_builder import FramePlacement, MapBuilder, MapLayers

log = logging.getLogger(__name__)

KEEP_PERIOD_S = 2.0        # wall seconds between two saves of the map at most


@dataclass
class Timings:
    frames: int = 0
    frame_ms_total: float = 0.0
    frame_ms_max: float = 0.0
    layers_ms_last: float = 0.0

    def add_frame(self, ms: float) -> None:
        self.frames += 1
        self.frame_ms_total += ms
        self.frame_ms_max = max(self.frame_ms_max, ms)

    @property
    def frame_ms_mean(self) -> float:
        return self.frame_ms_total / self.frames if self.frames else 0.0


def encode_png(image: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise ValueError("PNG encoding failed")
    return buf.tobytes()


class MapService:
    def __init__(self, cfg: StationConfig, source: FrameSource,
                 on_placement: Callable[[Frame, FramePlacement], None] | None = None,
                 robots_xy: Callable[[], list[tuple[float, float]]] | None = None,
                 on_layers: Callable[[MapLayers], None] | None = None, store: MissionStore | None = None):
        """``robots_xy`` says where the robots report themselves (world metres), to keep them out of the map;
        ``on_layers`` receives each re-derived map (obstacles, occupancy) on the map thread; ``store`` keeps
        the map across restarts (and gives back the one kept by the last run)."""
        camera = None
        if cfg.drone is not None:
            c = cfg.drone.camera
            camera = CameraModel(c.width_px, c.height_px, c.fx_px, c.fy_px)
        self.cfg = cfg.mapping
        self.builder = MapBuilder(cfg.mapping, cfg.map.bounds_m, camera)
        self.tie = MapTie(cfg.mapping.tie.params())
        self.source = source
        self.on_placement = on_placement
        self.robots_xy = robots_xy
        self.on_layers = on_layers
        self.timings = Timings()
        self.layers: MapLayers | None = None
        self.version = 0
        self.last_placement: FramePlacement | None = None
        self.last_frame: Frame | None = None
        self._lock = threading.Lock()          # guards the builder's stats read by the API, and the caches
        self._png: dict[str, tuple[int, bytes]] = {}
        self._layers_at = -float("inf")
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.last_placed_s: float | None = None    # frame time of the newest frame placed in the map
        self.store = store
        self.restored = False                      # the map was taken back from the store at start
        self._kept_blended = 0                     # the mosaic's frame count at the last save
        self._kept_at = -float("inf")
        if store is not None:
            self._restore()

    # -- keeping -------------------------------------------------------------------------
    def _restore(self) -> None:
        kept = self.store.load_map()
        if kept is None:
            return
        state, tiles = kept
        try:
            self.builder.restore(state["builder"], tiles)
            stamp_s, version = float(state["stamp_s"]), int(state["version"])
        except (ValueError, KeyError, TypeError) as exc:
            log.warning("the drone map kept in %s is not used: %s", self.store.path, exc)
            self.store.forget_map()
            return
        self._kept_blended = self.builder.mosaic.frames_blended
        self.layers, self.version, self.restored = self.builder.layers(stamp_s), version, True
        log.info("the drone map is restored from %s: %d tiles, %d frames", self.store.path, len(tiles),
                 self.frames_used)

    def keep(self, force: bool = False) -> None:
        """Save the tiles blended into since the last save and the builder's state (at most every
        ``KEEP_PERIOD_S`` unless ``force``); a failure is logged, the map goes on."""
        wall = time.monotonic()
        if self.store is None or (not force and wall - self._kept_at < KEEP_PERIOD_S):
            return
        with self._lock:
            blended = self.builder.mosaic.frames_blended
            if blended == self._kept_blended:
                return
            mosaic = self.builder.mosaic
            tiles = {k: mosaic.tile_png(k) for k in mosaic.changed_since(self._kept_blended)}
            state = {"builder": self.builder.state(), "version": self.version,
                     "stamp_s": self.layers.stamp_s if self.layers is not None else 0.0}
        try:
            self.store.save_map(state, tiles)
        except Exception as exc:            # a full disk must not stop the map
            log.error("could not keep the drone map in %s: %s", self.store.path, exc)
            return
        self._kept_blended, self._kept_at = blended, wall

    def growth(self, now_s: float, drone_link: str | None) -> tuple[bool, str | None]:
        """Whether the map is growing now, and if not, why (the mission goes on on the last map)."""
        if drone_link == "lost":
            return False, "the drone's link is lost: the map is the last one built"
        if self.last_placed_s is None:
            if self.restored:
                return False, "the map was restored after a restart: no frame placed since"
            return False, "no frame placed yet"
        quiet = now_s - self.last_placed_s
        if quiet > self.cfg.growing_within_s:
            return False, f"no frame placed for {quiet:.0f} s: the map is the last one built"
        return True, None

    # -- the loop ------------------------------------------------------------------------
    def process(self, frame: Frame) -> FramePlacement:
        robots = self.robots_xy() if self.robots_xy is not None else []
        t0 = time.perf_counter()
        with self._lock:
            placement = self.builder.add_frame(frame, robots)
            self.last_placement = placement
            self.last_frame = frame            # the camera's newest frame, for the API
            if placement.status != "rejected":
                self.last_placed_s = frame.stamp_s
        self.timings.add_frame((time.perf_counter() - t0) * 1000.0)
        if placement.status != "rejected" and frame.stamp_s - self._layers_at >= self.cfg.layers_period_s:
            self.refresh_layers(frame.stamp_s)
            self.keep()
        if placement.status == "rejected":
            log.debug("frame %d rejected: %s", frame.seq, placement.reason)
        if self.on_placement is not None:
            try:
                self.on_placement(frame, placement)
            except Exception:
                log.exception("placement callback failed")
        return placement

    def refresh_layers(self, stamp_s: float) -> None:
        t0 = time.perf_counter()
        with self._lock:
            layers = self.builder.layers(stamp_s)
        self.timings.layers_ms_last = (time.perf_counter() - t0) * 1000.0
        self._layers_at = stamp_s
        if layers is not None:
            self.layers = layers
            self.version += 1
            if self.on_layers is not None:
                try:
                    self.on_layers(layers)
                except Exception:
                    log.exception("map layers callback failed")

    def tie_to_slam(self, layers: MapLayers, slam_map: Callable[[int], MapSnapshot | OccupancyGrid | None]
                    ) -> TieOutcome | None:
        """S5, when due: match the leader's SLAM map on ``layers`` and, if it answers, tie the map to it
        from the next layers on.  ``slam_map(keyframes)`` gives the SLAM's newest keyframes (drawn here,
        at ``mapping.tie.res_m``) or its map itself, None while there is none."""
        if not self.tie.due(layers.stamp_s):
            return None
        p = self.tie.params
        local = slam_map(p.keyframes)
        if local is None:
            return None
        std = 0.0
        if isinstance(local, MapSnapshot):
            returns = sum(int((np.hypot(*kf.points.T) < p.range_m).sum()) for kf in local.keyframes)
            if returns < p.match.min_local_cells:       # too little to match: not worth drawing
                return self.tie.refuse(layers.stamp_s, self.builder.tie,
                                       f"the SLAM's newest keyframes have {returns} returns within "
                                       f"{p.range_m:g} m (at least {p.match.min_local_cells} needed)")
            std, local = local.std_m, local.occupancy(p.res_m, p.range_m).to_occupancy()
        outcome = self.tie.match(local, layers, layers.stamp_s, std)
        if outcome.tied:
            with self._lock:
                self.builder.set_tie(outcome.tie)
        return outcome

    def run(self) -> None:
        period = 1.0 / self.cfg.max_frame_hz
        next_at = 0.0
        while not self._stop.is_set():
            # At most max_frame_hz frames a second: the source keeps the newest ones meanwhile.
            wait = next_at - time.monotonic()
            if wait > 0 and self._stop.wait(wait):
                break
            try:
                frame = self.source.next_frame(0.2)
            except Exception:
                log.exception("frame source failed")
                self._stop.wait(1.0)
                continue
            if frame is None:
                continue
            next_at = time.monotonic() + period
            try:
                self.process(frame)
            except Exception:   # a bad frame must not stop the map
                log.exception("frame %d could not be processed", frame.seq)

    def start(self) -> None:
        self._thread = threading.Thread(target=self.run, name="map", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=3.0)
        self.source.close()
        self.keep(force=True)

    # -- reading -------------------------------------------------------------------------
    @property
    def frames_used(self) -> int:
        """Frames placed in the mosaic so far (by their pose alone, or registered)."""
        s = self.builder.stats
        return s.seeded + s.registered

    def png(self, kind: str) -> bytes | None:
        """``mosaic`` (BGRA, transparent where unseen) or ``occupancy`` (grey), cached per layers version."""
        layers = self.layers
        if layers is None:
            return None
        with self._lock:
            cached = self._png.get(kind)
            if cached is not None and cached[0] == self.version:
                return cached[1]
        if kind == "mosaic":
            img = layers.mosaic_bgra()
        elif kind == "occupancy":
            img = layers.occupancy.to_image()
        else:
            raise ValueError(f"unknown map image {kind!r}")
        data = encode_png(img)
        with self._lock:
            self._png[kind] = (self.version, data)
        return data

    def stats(self) -> dict:
        with self._lock:
            s = self.builder.stats
            g = self.builder.georef
            return {"frames": s.frames, "seeded": s.seeded, "registered": s.registered,
                    "rejected": s.rejected_total, "rejected_by_reason": dict(s.rejected),
                    "markers_seen": s.markers_seen, "tiles": len(self.builder.mosaic.tiles), "hot_tiles": self.builder.mosaic.hot_tiles,
                    "memory_bytes": self.builder.mosaic.memory_bytes,
                    "georef_offset_m": (g.tx_m, g.ty_m), "georef_frames": self.builder.fit.count,
                    "tie": self.builder.tie, "tie_last": self.tie.last, "ties": self.tie.tied,
                    "tie_refusals": self.tie.refused}
