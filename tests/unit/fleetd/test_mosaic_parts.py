"""Douglas–Peucker, the occupancy grid and the tiled mosaic, each on its own."""
import math

import cv2
import numpy as np
import pytest

from fleetd.mapping.douglas_peucker import simplify, simplify_closed
from fleetd.mapping.mosaic import Mosaic, MosaicGrid, tent_weight
from fleetd.mapping.occupancy import FREE, OCCUPIED, UNKNOWN, build_occupancy
from fleetd.mapping.polygon import point_segment_distance


def _max_deviation(points, kept, closed):
    segs = np.hstack([kept, np.roll(kept, -1, axis=0)]) if closed else np.hstack([kept[:-1], kept[1:]])
    return max(float(point_segment_distance(x, y, segs).min()) for x, y in points)


@pytest.mark.parametrize("seed", range(5))
def test_simplify_keeps_every_point_within_tolerance_and_matches_opencv(seed):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 4 * math.pi, 400)
    pts = np.column_stack([t * 10, 20 * np.sin(t) + rng.normal(0, 0.5, t.size)])
    kept = simplify(pts, 1.0)
    assert np.array_equal(kept[0], pts[0]) and np.array_equal(kept[-1], pts[-1])
    assert _max_deviation(pts, kept, closed=False) <= 1.0 + 1e-9
    # OpenCV's approxPolyDP is an independent implementation of the same algorithm on open curves
    ref = cv2.approxPolyDP(pts.astype(np.float32).reshape(-1, 1, 2), 1.0, False).reshape(-1, 2)
    assert abs(len(kept) - len(ref)) <= max(2, 0.1 * len(ref))


def test_simplify_closed_recovers_the_corners_wherever_the_trace_starts():
    square = [(0, 0), (10, 0), (10, 10), (0, 10)]
    ring = np.vstack([np.linspace(square[i], square[(i + 1) % 4], 25, endpoint=False) for i in range(4)])
    ring += np.random.default_rng(0).normal(0, 0.05, ring.shape)
    for start in (0, 7, 40, 63):
        kept = simplify_closed(np.roll(ring, -start, axis=0), 0.5)
        assert len(kept) == 4
        for corner in square:
            assert min(math.dist(corner, k) for k in kept) < 0.3
        assert _max_deviation(ring, kept, closed=True) <= 0.5


def test_simplify_rejects_negative_tolerance():
    with pytest.raises(ValueError):
        simplify(np.zeros((5, 2)), -1.0)


def test_occupancy_inflation_and_unknown():
    seen = np.zeros((40, 40), bool)
    seen[:, :30] = True                         # x < 7.5 m seen
    square = np.array([(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)])
    g = build_occupancy((0.0, 0.0, 10.0, 10.0), 0.25, [square], seen, inflate_m=0.5)
    assert g.value_at(5.0, 5.0) == OCCUPIED
    assert g.value_at(3.7, 5.0) == OCCUPIED       # within 0.5 m
    assert g.value_at(3.2, 5.0) == FREE
    assert g.value_at(9.0, 5.0) == UNKNOWN
    assert g.value_at(-1.0, 5.0) == UNKNOWN       # outside the grid
    img = g.to_image()
    assert img.shape == (40, 40) and img[0, 39] == 128 and img[39 - 20, 20] == 0   # north-up


def test_tent_weights_fall_linearly_to_the_edges():
    w = tent_weight(10, 20)
    assert w.max() <= 1.0 and w[0, 0] < 0.01 and w[4:6, 9:11].min() > 0.85
    row = w[5]
    assert np.allclose(np.diff(row[:10]), np.diff(row[:10])[0])   # linear


def test_mosaic_reproduces_a_frame_and_allocates_tiles_only_where_it_lands():
    grid = MosaicGrid(0.1, 0.0, 0.0)
    m = Mosaic(grid, tile_px=64)
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur(rng.integers(0, 255, (100, 150, 3)).astype(np.uint8), (0, 0), 2)
    shift = np.array([[1.0, 0, 1000.0], [0, 1.0, 20.0], [0, 0, 1.0]])   # 100 m east
    m.blend(img, shift)
    colour, weight = m.crop(1000, 20, 1150, 120)
    inner = weight > 0.2
    assert np.abs(colour[inner] - img[inner]).max() < 1.0
    assert len(m.tiles) <= 4 * 3 and m.memory_bytes == m.hot_tiles * 64 * 64 * 16
    # a long strip of frames: tiles grow with the strip, not with its bounding box squared
    for k in range(20):
        m.blend(img, np.array([[1.0, 0, 1000.0 + 120 * k], [0, 1.0, 20.0], [0, 0, 1.0]]))
    assert len(m.tiles) <= 3 * (2400 // 64 + 2)


def test_mosaic_weight_is_capped_so_changes_show_through():
    m = Mosaic(MosaicGrid(0.1, 0.0, 0.0), tile_px=64, max_weight=2.0)
    grey, white = np.full((50, 50, 3), 100, np.uint8), np.full((50, 50, 3), 250, np.uint8)
    for _ in range(20):
        m.blend(grey, np.eye(3))
    for _ in range(6):
        m.blend(white, np.eye(3))
    colour, weight = m.crop(0, 0, 50, 50)
    assert weight.max() <= 2.0 + 1e-4
    assert colour[25, 25, 0] > 200   # the new ground took over after a few frames


def test_old_tiles_are_kept_compressed_and_come_back_unchanged():
    rng = np.random.default_rng(1)
    img = cv2.GaussianBlur(rng.integers(0, 255, (100, 150, 3)).astype(np.uint8), (0, 0), 2)
    m = Mosaic(MosaicGrid(0.1, 0.0, 0.0), tile_px=64, max_hot_tiles=4)
    m.blend(img, np.eye(3))
    before, w_before = m.crop(0, 0, 150, 100)
    for k in range(1, 30):   # fly away: the first tiles go cold
        m.blend(img, np.array([[1.0, 0, 200.0 * k], [0, 1.0, 0], [0, 0, 1.0]]))
    assert m.hot_tiles <= 4 < len(m.tiles)
    assert m.memory_bytes < len(m.tiles) * 64 * 64 * 16 / 3
    after, w_after = m.crop(0, 0, 150, 100)
    seen = w_before > 0.1
    assert np.abs(after[seen] - before[seen]).max() <= 1.0                    # 8-bit colour
    assert np.abs(w_after - w_before).max() <= m.max_weight / 255 + 1e-6     # 8-bit weight
    m.blend(img, np.eye(3))   # a frame lands there again: warmed up and blended
    again, w_again = m.crop(0, 0, 150, 100)
    assert np.abs(again[seen] - before[seen]).max() <= 1.5 and (w_again[seen] > w_after[seen]).all()
