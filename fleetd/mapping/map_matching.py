"""Map matching (S5): the similarity transform that lays the leader's SLAM map on the drone's map.

As the thesis describes it: Harris corners on both maps (A on the local map, A' on the
global one); straight segments between nearby corners on the local map are compared with
segments between corners on the global map by the cosine of their angle,
C_θ = (a · b) / (|a| |b|), and pairs above C'_θ (and of a compatible length) become point
pairs Q ↔ Q'; from ≥ 4 pairs the transform T = (θ, x, y, m), g = m R(θ) l + (x, y), is the
least-squares solution.

Made robust, because most pairs a cosine accepts are wrong: every accepted segment pair is a
hypothesis of T (two point pairs fix a similarity), and a consensus over them (RANSAC-style:
each hypothesis scored by how many of all local corners land on a global corner within
``inlier_m``) picks the one most corners agree with.  Its inliers give the least-squares T,
which a few rounds of ICP on the occupied cells then refine.  The confidence is the
fraction of the local map's occupied cells that land within ``verify_m`` of an occupied
cell of the global map, over those that land where the global map has seen (not unknown,
and not at its edge); below ``min_confidence``, with fewer than ``min_pairs`` corner pairs, or
with less overlap than ``min_local_cells`` cells and ``min_overlap`` of them, `match_maps` refuses (`MapMatchRefused`, with why) instead of answering.

Frames: each grid carries its own origin and resolution (`OccupancyGrid`); the local map's
cells are in its frame (the SLAM's map frame), the answer maps them into the global map's
frame.  ``prior`` is the transform believed beforehand (identity when the SLAM frame is
already world-aligned), and C'_θ, the scale bounds and ``max_shift_m`` are taken around it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial import cKDTree

from fleetd.mapping.occupancy import OCCUPIED, OccupancyGrid


@dataclass(frozen=True)
class Similarity2D:
    """global = scale · R(theta) · local + (tx, ty); metres and radians."""

    theta_rad: float = 0.0
    tx_m: float = 0.0
    ty_m: float = 0.0
    scale: float = 1.0

    def matrix(self) -> np.ndarray:
        c, s = self.scale * math.cos(self.theta_rad), self.scale * math.sin(self.theta_rad)
        return np.array([[c, -s, self.tx_m], [s, c, self.ty_m], [0.0, 0.0, 1.0]])

    def apply(self, points: np.ndarray) -> np.ndarray:
        m = self.matrix()
        return points @ m[:2, :2].T + m[:2, 2]

    def inverse(self) -> "Similarity2D":
        inv = np.linalg.inv(self.matrix())
        scale = math.hypot(inv[0, 0], inv[1, 0])
        return Similarity2D(math.atan2(inv[1, 0], inv[0, 0]), float(inv[0, 2]), float(inv[1, 2]), scale)


@dataclass(frozen=True)
class MatchParams:
    max_corners: int = field(default=80, metadata={"ge": 4})
    corner_quality: float = field(default=0.02, metadata={"gt": 0, "lt": 1})   # of the strongest Harris response
    corner_spacing_m: float = field(default=0.8, metadata={"gt": 0})
    neighbours: int = field(default=8, metadata={"ge": 1})            # segments: each corner to its nearest
    min_segment_m: float = field(default=1.0, metadata={"gt": 0})
    max_segment_m: float = field(default=20.0, metadata={"gt": 0})
    cos_min: float = field(default=math.cos(math.radians(12)), metadata={"gt": 0, "le": 1})   # C'_θ
    scale_tol: float = field(default=0.08, metadata={"ge": 0})        # |m / m_prior - 1| at most
    max_shift_m: float = field(default=10.0, metadata={"gt": 0})     # how far the prior may be off, at the local map's centre
    max_hypotheses: int = field(default=30000, metadata={"ge": 1})
    inlier_m: float = field(default=0.4, metadata={"gt": 0})
    min_pairs: int = field(default=6, metadata={"ge": 4})
    icp_rounds: int = field(default=8, metadata={"ge": 0})
    verify_m: float = field(default=0.25, metadata={"gt": 0})
    min_confidence: float = field(default=0.75, metadata={"gt": 0, "le": 1})
    min_local_cells: int = field(default=200, metadata={"ge": 1})
    # Less overlap than this leaves the rotation to a small patch, and the far side of the local
    # map swings by decimetres: refuse rather than extrapolate.
    min_overlap: float = field(default=0.45, metadata={"ge": 0, "le": 1})


@dataclass(frozen=True)
class MapMatch:
    transform: Similarity2D       # local map frame -> global map frame
    confidence: float             # fraction of the overlapping local occupied cells on global ones, 0..1
    pairs: int                    # corner pairs behind the least-squares fit
    hypotheses: int               # segment pairs tried


class MapMatchRefused(ValueError):
    """The maps could not be matched with enough confidence; ``confidence`` is the best seen."""

    def __init__(self, why: str, confidence: float = 0.0):
        super().__init__(why)
        self.confidence = confidence


def occupied_points(grid: OccupancyGrid) -> np.ndarray:
    """Centres (n x 2, m, the grid's frame) of the occupied cells."""
    rows, cols = np.nonzero(grid.cells == OCCUPIED)
    return np.column_stack([grid.x0_m + (cols + 0.5) * grid.res_m, grid.y0_m + (rows + 0.5) * grid.res_m])


def harris_corners(grid: OccupancyGrid, params: MatchParams = MatchParams()) -> np.ndarray:
    """Harris corners (n x 2, m) of the obstacles' outlines: filled areas and lidar outlines alike."""
    occ = (grid.cells == OCCUPIED).astype(np.uint8)
    outline = cv2.morphologyEx(occ, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)).astype(np.float32)
    outline = cv2.GaussianBlur(outline, (0, 0), 1.0)
    found = cv2.goodFeaturesToTrack(outline, params.max_corners, params.corner_quality,
                                    max(1.0, params.corner_spacing_m / grid.res_m), blockSize=5,
                                    useHarrisDetector=True, k=0.04)
    if found is None:
        return np.zeros((0, 2))
    px = found.reshape(-1, 2)
    return np.column_stack([grid.x0_m + (px[:, 0] + 0.5) * grid.res_m, grid.y0_m + (px[:, 1] + 0.5) * grid.res_m])


def segments(corners: np.ndarray, params: MatchParams) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, k) of each corner and its nearest ``neighbours`` within the length bounds."""
    if len(corners) < 2:
        return np.zeros(0, int), np.zeros(0, int)
    k = min(params.neighbours + 1, len(corners))
    d, nb = cKDTree(corners).query(corners, k=k)
    i = np.repeat(np.arange(len(corners)), k - 1)
    j, dist = nb[:, 1:].ravel(), d[:, 1:].ravel()
    keep = (dist >= params.min_segment_m) & (dist <= params.max_segment_m) & (i < j)
    return i[keep], j[keep]


def similarity_from_pairs(local: np.ndarray, glob: np.ndarray) -> Similarity2D:
    """Least-squares similarity (Umeyama) with glob ≈ m R local + t, from n ≥ 2 point pairs."""
    ml, mg = local.mean(axis=0), glob.mean(axis=0)
    a, b = local - ml, glob - mg
    var = (a * a).sum()
    # In 2D, with complex numbers: b ≈ s · a, s = m e^{iθ} = Σ conj(a) b / Σ |a|²
    sxx = (a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]).sum()
    sxy = (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()
    theta = math.atan2(sxy, sxx)
    scale = math.hypot(sxx, sxy) / max(var, 1e-12)
    c, s = scale * math.cos(theta), scale * math.sin(theta)
    t = mg - np.array([c * ml[0] - s * ml[1], s * ml[0] + c * ml[1]])
    return Similarity2D(theta, float(t[0]), float(t[1]), scale)


def match_maps(local: OccupancyGrid, glob: OccupancyGrid, prior: Similarity2D = Similarity2D(),
               params: MatchParams = MatchParams()) -> MapMatch:
    """The transform of ``local`` onto ``glob`` near ``prior``; `MapMatchRefused` when unsure."""
    local_cells = occupied_points(local)
    glob_cells = occupied_points(glob)
    if len(local_cells) < params.min_local_cells:
        raise MapMatchRefused(f"the local map has {len(local_cells)} occupied cells "
                              f"(at least {params.min_local_cells} needed)")
    if len(glob_cells) == 0:
        raise MapMatchRefused("the global map has no obstacles")
    lc = prior.apply(harris_corners(local, params))           # local corners, in the global frame by the prior
    gc = harris_corners(glob, params)
    if len(lc) < params.min_pairs or len(gc) < params.min_pairs:
        raise MapMatchRefused(f"too few corners (local {len(lc)}, global {len(gc)}; {params.min_pairs} needed)")
    hyps = _hypotheses(lc, gc, params)
    if len(hyps) == 0:
        raise MapMatchRefused("no segment pair agrees in direction (C_θ) and length")
    gtree = cKDTree(gc)
    best = _consensus(hyps, lc, gtree, params)
    pairs = _inlier_pairs(best, lc, gc, gtree, params)
    for _ in range(3):
        if len(pairs[0]) < params.min_pairs:
            break
        best = similarity_from_pairs(lc[pairs[0]], gc[pairs[1]])
        pairs = _inlier_pairs(best, lc, gc, gtree, params)
    n_pairs = len(pairs[0])
    if n_pairs < params.min_pairs:
        raise MapMatchRefused(f"only {n_pairs} corner pairs agree ({params.min_pairs} needed)")
    # ICP on the occupied cells (the prior folded in), then the confidence: both over the cells
    # that land where the global map has seen (its edge would pull them, and cannot vouch for them).
    cells = prior.apply(local_cells)
    cell_tree = cKDTree(glob_cells)
    seen = _seen_area(glob, 2 * params.inlier_m)
    t = best
    for _ in range(params.icp_rounds):
        moved = t.apply(cells)
        d, idx = cell_tree.query(moved, distance_upper_bound=2 * params.inlier_m)
        ok = np.isfinite(d) & seen(moved)
        if ok.sum() < params.min_local_cells // 2:
            break
        t = similarity_from_pairs(cells[ok], glob_cells[idx[ok]])
    moved = t.apply(cells)
    inside = seen(moved)
    if inside.sum() < params.min_local_cells or inside.mean() < params.min_overlap:
        raise MapMatchRefused(f"only {int(inside.sum())} of the local map's occupied cells fall where the global "
                              f"map has seen (at least {params.min_local_cells} and {params.min_overlap:.0%} needed): "
                              "too little overlap")
    d, _ = cell_tree.query(moved[inside], distance_upper_bound=params.verify_m)
    confidence = float(np.isfinite(d).mean())
    if confidence < params.min_confidence:
        raise MapMatchRefused(f"confidence {confidence:.2f} is below {params.min_confidence}", confidence)
    total = compose(t, prior)
    turn = abs(math.remainder(total.theta_rad - prior.theta_rad, 2 * math.pi))
    if abs(total.scale / prior.scale - 1.0) > params.scale_tol * 1.5 or turn > math.acos(params.cos_min) * 1.5:
        raise MapMatchRefused(f"the answer (scale {total.scale:.3f}, rotation {math.degrees(total.theta_rad):.1f} deg) "
                              f"is far from the prior's ({prior.scale:.3f}, {math.degrees(prior.theta_rad):.1f} deg)",
                              confidence)
    return MapMatch(total, confidence, n_pairs, len(hyps))


def _seen_area(grid: OccupancyGrid, margin_m: float):
    """A test of points (n x 2, m): inside the grid's seen (not unknown) cells, ``margin_m`` from their edge."""
    seen = (grid.cells != -1).astype(np.uint8)
    seen = np.pad(seen, 1)                         # outside the grid is unseen too
    r = max(1, int(math.ceil(margin_m / grid.res_m)))
    seen = cv2.erode(seen, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))[1:-1, 1:-1]

    def test(points: np.ndarray) -> np.ndarray:
        col = np.floor((points[:, 0] - grid.x0_m) / grid.res_m).astype(int)
        row = np.floor((points[:, 1] - grid.y0_m) / grid.res_m).astype(int)
        ok = (row >= 0) & (row < seen.shape[0]) & (col >= 0) & (col < seen.shape[1])
        out = np.zeros(len(points), bool)
        out[ok] = seen[row[ok], col[ok]] > 0
        return out
    return test


def compose(a: Similarity2D, b: Similarity2D) -> Similarity2D:
    """a ∘ b: first b, then a."""
    m = a.matrix() @ b.matrix()
    return Similarity2D(math.atan2(m[1, 0], m[0, 0]), float(m[0, 2]), float(m[1, 2]), math.hypot(m[0, 0], m[1, 0]))


def _hypotheses(lc: np.ndarray, gc: np.ndarray, params: MatchParams) -> np.ndarray:
    """Similarities (h x 4: c, s, tx, ty with c = m cosθ, s = m sinθ) of segment pairs with C_θ ≥ C'_θ."""
    li, lk = segments(lc, params)
    gi, gk = segments(gc, params)
    if len(li) == 0 or len(gi) == 0:
        return np.zeros((0, 4))
    gi, gk = np.concatenate([gi, gk]), np.concatenate([gk, gi])        # both directions of a global segment
    lv, gv = lc[lk] - lc[li], gc[gk] - gc[gi]
    ll, gl = np.linalg.norm(lv, axis=1), np.linalg.norm(gv, axis=1)
    cos = (lv @ gv.T) / np.outer(ll, gl)                                # C_θ of every segment pair
    ratio = gl[None, :] / ll[:, None]
    a, b = np.nonzero((cos >= params.cos_min) & (np.abs(ratio - 1.0) <= params.scale_tol))
    if len(a) > params.max_hypotheses:                                  # an even thinning: deterministic
        keep = np.linspace(0, len(a) - 1, params.max_hypotheses).round().astype(int)
        a, b = a[keep], b[keep]
    # the similarity taking local segment a onto global segment b: s = gv / lv as complex numbers
    lz = lv[a, 0] + 1j * lv[a, 1]
    gz = gv[b, 0] + 1j * gv[b, 1]
    s = gz / lz
    p0 = lc[li[a], 0] + 1j * lc[li[a], 1]
    q0 = gc[gi[b], 0] + 1j * gc[gi[b], 1]
    t = q0 - s * p0
    centre = lc[:, 0].mean() + 1j * lc[:, 1].mean()
    near = np.abs(s * centre + t - centre) <= params.max_shift_m      # moves the local map's centre plausibly
    return np.column_stack([s.real, s.imag, t.real, t.imag])[near]


def _consensus(hyps: np.ndarray, lc: np.ndarray, gtree: cKDTree, params: MatchParams) -> Similarity2D:
    """The hypothesis under which most local corners land within ``inlier_m`` of a global corner."""
    c, s, tx, ty = (hyps[:, k, None] for k in range(4))
    x = c * lc[None, :, 0] - s * lc[None, :, 1] + tx
    y = s * lc[None, :, 0] + c * lc[None, :, 1] + ty
    d, _ = gtree.query(np.stack([x, y], axis=-1).reshape(-1, 2), distance_upper_bound=params.inlier_m)
    d = d.reshape(len(hyps), len(lc))
    hit = np.isfinite(d)
    count = hit.sum(axis=1)
    residual = np.where(hit, d, 0.0).sum(axis=1) / np.maximum(count, 1)
    best = int(np.lexsort((residual, -count))[0])
    cb, sb, txb, tyb = hyps[best]
    return Similarity2D(math.atan2(sb, cb), float(txb), float(tyb), math.hypot(cb, sb))


def _inlier_pairs(t: Similarity2D, lc, gc, gtree: cKDTree, params: MatchParams):
    d, idx = gtree.query(t.apply(lc), distance_upper_bound=params.inlier_m)
    ok = np.isfinite(d)
    li, gi = np.flatnonzero(ok), idx[ok]
    # one global corner takes one local corner: the nearest
    order = np.argsort(d[ok])
    _, first = np.unique(gi[order], return_index=True)
    keep = order[first]
    return li[keep], gi[keep]
