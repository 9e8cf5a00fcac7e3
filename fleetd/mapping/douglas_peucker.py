"""Douglas–Peucker line simplification (S3), for open polylines and closed obstacle contours.

``simplify(points, tol)`` keeps the fewest vertices such that every dropped point lies
within ``tol`` of the simplified line (the classic recursion, run on an explicit stack so
long contours cannot exhaust Python's recursion limit).

The modification for closed contours (``simplify_closed``): a traced contour starts at an
arbitrary pixel, and splitting it there would keep that pixel as a vertex.  Instead the
ring is split at two vertices that are far apart on it — the vertex farthest from the
centroid and the vertex farthest from that one — and each half is simplified; so the
result does not depend on where the trace began, and the split points are true corners
of the outline.
"""
from __future__ import annotations

import numpy as np


def _keep_mask(points: np.ndarray, tol: float) -> np.ndarray:
    n = len(points)
    keep = np.zeros(n, bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = points[i], points[j]
        seg = points[i + 1:j]
        ab = b - a
        length = float(np.hypot(ab[0], ab[1]))
        if length < 1e-12:
            d = np.hypot(seg[:, 0] - a[0], seg[:, 1] - a[1])
        else:
            d = np.abs(ab[0] * (seg[:, 1] - a[1]) - ab[1] * (seg[:, 0] - a[0])) / length
        k = int(np.argmax(d))
        if d[k] > tol:
            m = i + 1 + k
            keep[m] = True
            stack.append((i, m))
            stack.append((m, j))
    return keep


def simplify(points: np.ndarray, tol: float) -> np.ndarray:
    """Simplify an open polyline ((N, 2) array); the end points are always kept."""
    pts = np.asarray(points, dtype=float)
    if tol < 0:
        raise ValueError("tolerance must be >= 0")
    if len(pts) < 3:
        return pts.copy()
    return pts[_keep_mask(pts, tol)]


def simplify_closed(ring: np.ndarray, tol: float) -> np.ndarray:
    """Simplify a closed contour ((N, 2), the last vertex joins the first); returns the kept vertices in order."""
    pts = np.asarray(ring, dtype=float)
    if tol < 0:
        raise ValueError("tolerance must be >= 0")
    if len(pts) > 1 and np.allclose(pts[0], pts[-1]):
        pts = pts[:-1]
    if len(pts) <= 3:
        return pts.copy()
    c = pts.mean(axis=0)
    i = int(np.argmax(np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1])))
    j = int(np.argmax(np.hypot(pts[:, 0] - pts[i, 0], pts[:, 1] - pts[i, 1])))
    i, j = min(i, j), max(i, j)
    first = pts[i:j + 1]
    second = np.vstack([pts[j:], pts[:i + 1]])
    out = np.vstack([simplify(first, tol)[:-1], simplify(second, tol)[:-1]])
    return out
