"""The mosaic (S2): frames blended into a tiled raster with linear-weighted blending.

Pixel grid: mosaic pixel (u, v) covers the ground square whose centre is at
``x = x_ref + (u + 0.5) * res_m``, ``y = y_ref - (v + 0.5) * res_m`` in the mosaic's own
plane (ENU metres before georeferencing, see `fleetd.mapping.georeference`): u grows east,
v grows south, so the image is north-up.  ``(x_ref, y_ref)`` is a fixed anchor (the north-west
corner of the configured world); the grid extends without limit in every direction.

Storage: square tiles of ``tile_px`` pixels, allocated only where a frame lands.  The
``max_hot_tiles`` most recently blended tiles hold the weighted colour sum and the weight
sum in float32 (16 bytes a pixel: a 256² tile is 1 MiB); older ones are kept "cold", as the
blended colour and the weight in 8 bits, PNG-compressed in memory (a tenth of that or
less), and warmed up again when a frame lands on them.  Memory grows with the area
covered, not with its bounding box, and the float part of it is bounded.

Blending: each frame's weight falls linearly from 1 at its centre to 0 at its edges, along
each axis (a product of two tents), so seams fade instead of cutting.  The accumulated
weight per pixel is capped at ``max_weight``: the mosaic keeps a memory of a few frames,
and a change on the ground (a new obstacle) takes over after a few passes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np


@dataclass(frozen=True)
class MosaicGrid:
    """The mosaic's pixel grid in its plane: resolution and anchor (metres)."""

    res_m: float
    x_ref: float
    y_ref: float

    def plane_to_px(self) -> np.ndarray:
        """3x3 affine: plane (x, y, 1) -> mosaic pixel (u, v, 1)."""
        r = self.res_m
        return np.array([[1.0 / r, 0.0, -self.x_ref / r - 0.5], [0.0, -1.0 / r, self.y_ref / r - 0.5], [0.0, 0.0, 1.0]])

    def px_to_plane(self) -> np.ndarray:
        r = self.res_m
        return np.array([[r, 0.0, self.x_ref + 0.5 * r], [0.0, -r, self.y_ref - 0.5 * r], [0.0, 0.0, 1.0]])


@lru_cache(maxsize=8)
def tent_weight(h: int, w: int) -> np.ndarray:
    """Linear-weighted blending weights of an h x w frame: 1 at the centre, falling linearly to 0 at each edge."""
    wy = 1.0 - np.abs((np.arange(h) + 0.5) / h * 2.0 - 1.0)
    wx = 1.0 - np.abs((np.arange(w) + 0.5) / w * 2.0 - 1.0)
    out = (wy[:, None] * wx[None, :]).astype(np.float32)
    out.setflags(write=False)
    return out


@dataclass
class Tile:
    acc: np.ndarray | None         # (T, T, 4) float32: weighted B, G, R and the weight; None when cold
    updated: int = 0               # sequence number of the last frame blended into it
    packed: bytes | None = None    # cold: PNG of (B, G, R, weight / max_weight * 255) in 8 bits


class Mosaic:
    def __init__(self, grid: MosaicGrid, tile_px: int = 256, max_weight: float = 3.0, max_hot_tiles: int = 64):
        if tile_px < 16:
            raise ValueError("tile_px must be at least 16")
        if max_hot_tiles < 4:
            raise ValueError("max_hot_tiles must be at least 4 (a frame can touch four tiles)")
        self.grid, self.tile_px, self.max_weight, self.max_hot_tiles = grid, tile_px, max_weight, max_hot_tiles
        self.tiles: dict[tuple[int, int], Tile] = {}
        self.frames_blended = 0

    def _encode(self, acc: np.ndarray) -> bytes:
        """A tile's accumulators as the PNG of (B, G, R, weight / max_weight * 255) in 8 bits."""
        w = acc[..., 3]
        colour = acc[..., :3] / np.maximum(w, 1e-6)[..., None]
        q = np.dstack([colour, w * (255.0 / self.max_weight)])
        ok, buf = cv2.imencode(".png", np.clip(q + 0.5, 0, 255).astype(np.uint8), [cv2.IMWRITE_PNG_COMPRESSION, 1])
        if not ok:
            raise ValueError("PNG encoding of a mosaic tile failed")
        return buf.tobytes()

    def _pack(self, tile: Tile) -> None:
        tile.packed, tile.acc = self._encode(tile.acc), None

    def _acc(self, tile: Tile) -> np.ndarray:
        """The tile's float accumulators (unpacked from its cold form when needed)."""
        if tile.acc is not None:
            return tile.acc
        q = cv2.imdecode(np.frombuffer(tile.packed, np.uint8), cv2.IMREAD_UNCHANGED).astype(np.float32)
        w = q[..., 3] * (self.max_weight / 255.0)
        return np.dstack([q[..., :3] * w[..., None], w])

    def _cool_down(self) -> None:
        hot = [t for t in self.tiles.values() if t.acc is not None]
        if len(hot) > self.max_hot_tiles:
            for t in sorted(hot, key=lambda t: t.updated)[:len(hot) - self.max_hot_tiles]:
                self._pack(t)

    # -- writing -------------------------------------------------------------------------
    def blend(self, image: np.ndarray, image_to_px: np.ndarray, mask: np.ndarray | None = None) -> int:
        """Blend ``image`` (H x W x 3 BGR) placed by the 3x3 homography image pixel -> mosaic pixel.

        ``mask`` (H x W, 0..1) removes parts of the frame (e.g. robots, which move); returns
        the number of tiles touched."""
        h, w = image.shape[:2]
        weight = tent_weight(h, w) if mask is None else tent_weight(h, w) * mask.astype(np.float32)
        src = np.dstack([image.astype(np.float32) * weight[..., None], weight])
        corners = cv2.perspectiveTransform(np.array([[[0, 0], [w, 0], [w, h], [0, h]]], np.float32),
                                           image_to_px.astype(np.float64))[0]
        u0, v0 = np.floor(corners.min(axis=0)).astype(int)
        u1, v1 = np.ceil(corners.max(axis=0)).astype(int)
        t = self.tile_px
        self.frames_blended += 1
        touched = 0
        for tv in range(math.floor(v0 / t), math.floor(v1 / t) + 1):
            for tu in range(math.floor(u0 / t), math.floor(u1 / t) + 1):
                shift = np.array([[1.0, 0.0, -tu * t], [0.0, 1.0, -tv * t], [0.0, 0.0, 1.0]])
                warped = cv2.warpPerspective(src, shift @ image_to_px, (t, t), flags=cv2.INTER_LINEAR,
                                             borderMode=cv2.BORDER_CONSTANT, borderValue=0)
                if not warped[..., 3].any():
                    continue
                tile = self.tiles.get((tu, tv))
                if tile is None:
                    tile = self.tiles[(tu, tv)] = Tile(np.zeros((t, t, 4), np.float32))
                elif tile.acc is None:
                    tile.acc, tile.packed = self._acc(tile), None
                acc = tile.acc
                acc += warped
                over = acc[..., 3] > self.max_weight
                if over.any():
                    acc[over] *= (self.max_weight / acc[over, 3])[:, None]
                tile.updated = self.frames_blended
                touched += 1
        self._cool_down()
        return touched

    # -- keeping -------------------------------------------------------------------------
    def changed_since(self, frames_blended: int) -> list[tuple[int, int]]:
        """Keys (tu, tv) of the tiles blended into after the ``frames_blended``-th frame."""
        return [k for k, t in self.tiles.items() if t.updated > frames_blended]

    def tile_png(self, key: tuple[int, int]) -> bytes:
        """Tile ``key`` in its 8-bit PNG form (the cold form; a hot tile stays hot)."""
        tile = self.tiles[key]
        return tile.packed if tile.acc is None else self._encode(tile.acc)

    def load_tile(self, key: tuple[int, int], png: bytes, updated: int = 0) -> None:
        """Put back a tile kept by `tile_png` (cold); raises ValueError if ``png`` is not such a tile."""
        q = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
        if q is None or q.shape != (self.tile_px, self.tile_px, 4) or q.dtype != np.uint8:
            raise ValueError(f"tile {key} is not a {self.tile_px}x{self.tile_px} BGRA PNG")
        self.tiles[key] = Tile(None, updated, bytes(png))

    # -- reading -------------------------------------------------------------------------
    def extent_px(self) -> tuple[int, int, int, int] | None:
        """(u0, v0, u1, v1) of the allocated tiles (u1, v1 exclusive), or None when empty."""
        if not self.tiles:
            return None
        t = self.tile_px
        us = [k[0] for k in self.tiles]
        vs = [k[1] for k in self.tiles]
        return min(us) * t, min(vs) * t, (max(us) + 1) * t, (max(vs) + 1) * t

    def crop(self, u0: int, v0: int, u1: int, v1: int) -> tuple[np.ndarray, np.ndarray]:
        """The blended colour (float32 BGR, 0 where nothing was seen) and the weight of a pixel box."""
        t = self.tile_px
        acc = np.zeros((v1 - v0, u1 - u0, 4), np.float32)
        for tv in range(math.floor(v0 / t), math.floor((v1 - 1) / t) + 1):
            for tu in range(math.floor(u0 / t), math.floor((u1 - 1) / t) + 1):
                tile = self.tiles.get((tu, tv))
                if tile is None:
                    continue
                a0, b0 = max(u0, tu * t), max(v0, tv * t)
                a1, b1 = min(u1, (tu + 1) * t), min(v1, (tv + 1) * t)
                acc[b0 - v0:b1 - v0, a0 - u0:a1 - u0] = self._acc(tile)[b0 - tv * t:b1 - tv * t, a0 - tu * t:a1 - tu * t]
        weight = acc[..., 3]
        colour = acc[..., :3] / np.maximum(weight, 1e-6)[..., None]
        return colour, weight

    def view(self, view_to_px: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """The mosaic as seen through the 3x3 homography view pixel -> mosaic pixel, at ``size`` (w, h)."""
        w, h = size
        corners = cv2.perspectiveTransform(np.array([[[0, 0], [w, 0], [w, h], [0, h]]], np.float32),
                                           view_to_px.astype(np.float64))[0]
        u0, v0 = np.floor(corners.min(axis=0)).astype(int) - 1
        u1, v1 = np.ceil(corners.max(axis=0)).astype(int) + 2
        colour, weight = self.crop(int(u0), int(v0), int(u1), int(v1))
        shift = np.array([[1.0, 0.0, -u0], [0.0, 1.0, -v0], [0.0, 0.0, 1.0]])
        m = shift @ view_to_px
        flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
        return (cv2.warpPerspective(colour, m, size, flags=flags, borderMode=cv2.BORDER_CONSTANT, borderValue=0),
                cv2.warpPerspective(weight, m, size, flags=flags, borderMode=cv2.BORDER_CONSTANT, borderValue=0))

    def image(self) -> tuple[np.ndarray, np.ndarray, tuple[int, int]] | None:
        """The whole mosaic: BGR uint8, the weight (float32) and the pixel of its top-left corner."""
        ext = self.extent_px()
        if ext is None:
            return None
        u0, v0, u1, v1 = ext
        colour, weight = self.crop(u0, v0, u1, v1)
        return np.clip(colour + 0.5, 0, 255).astype(np.uint8), weight, (u0, v0)

    @property
    def memory_bytes(self) -> int:
        return sum(t.acc.nbytes if t.acc is not None else len(t.packed) for t in self.tiles.values())

    @property
    def hot_tiles(self) -> int:
        return sum(t.acc is not None for t in self.tiles.values())
