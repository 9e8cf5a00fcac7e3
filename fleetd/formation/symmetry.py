"""The symmetry group of a formation (S9): the permutations of its slots that the rotations and
reflections of the plane mapping the slot set onto itself induce.

A finite planar point set's symmetries fix its centroid and form a cyclic or dihedral group.
Candidates are the rotations and reflections that carry one point farthest from the centroid
onto each point at the same distance; a candidate that maps every slot onto a slot (within
``tol_m``) is a symmetry.  A permutation is a tuple ``g`` with ``g[s]`` the slot that slot ``s``
goes to.  ``heading=True`` keeps only the symmetries that also keep the direction of travel
(+x), the ones a moving formation cannot tell apart from itself: the identity and the mirror
about the axis of travel.
"""
from __future__ import annotations

import math

import numpy as np

Perm = tuple[int, ...]


def _match(points: np.ndarray, mapped: np.ndarray, tol_m: float) -> Perm | None:
    d = np.linalg.norm(mapped[:, None, :] - points[None, :, :], axis=2)
    target = d.argmin(axis=1)
    if not np.all(d[np.arange(len(points)), target] <= tol_m) or len(set(target.tolist())) != len(points):
        return None
    return tuple(int(t) for t in target)


def symmetry_group(points, tol_m: float = 1e-6, heading: bool = False) -> list[Perm]:
    """The slot permutations of the formation's symmetries, the identity first."""
    p = np.asarray(points, float)
    n = len(p)
    identity = tuple(range(n))
    if n <= 1:
        return [identity]
    q = p - p.mean(axis=0)
    r = np.linalg.norm(q, axis=1)
    if r.max() <= tol_m:
        return [identity]
    a = int(r.argmax())
    phi_a = math.atan2(q[a, 1], q[a, 0])
    found: dict[Perm, None] = {identity: None}
    for b in np.nonzero(np.abs(r - r[a]) <= tol_m)[0]:
        phi_b = math.atan2(q[b, 1], q[b, 0])
        for linear in (_rotation(phi_b - phi_a), _reflection((phi_a + phi_b) / 2.0)):
            if heading and not np.allclose(linear @ np.array([1.0, 0.0]), [1.0, 0.0], atol=1e-9):
                continue
            g = _match(q, q @ linear.T, tol_m)
            if g is not None:
                found.setdefault(g, None)
    if heading:
        # the mirror about the axis of travel maps a onto a point with the same x, maybe not b
        g = _match(q, q * np.array([1.0, -1.0]), tol_m)
        if g is not None:
            found.setdefault(g, None)
    return list(found)


def _rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def _reflection(axis: float) -> np.ndarray:
    c, s = math.cos(2 * axis), math.sin(2 * axis)
    return np.array([[c, s], [s, -c]])


def compose(g: Perm, h: Perm) -> Perm:
    """g after h: slot s goes to g[h[s]]."""
    return tuple(g[h[s]] for s in range(len(h)))


def is_group(perms: list[Perm]) -> bool:
    """Closed under composition and inverses (a finite set closed under composition is a group)."""
    s = set(perms)
    return all(compose(g, h) in s for g in s for h in s)


def stabiliser(group: list[Perm], slot: int) -> list[Perm]:
    """The symmetries that keep ``slot`` where it is (e.g. the leader's slot)."""
    return [g for g in group if g[slot] == slot]


def cycles(g: Perm) -> list[int]:
    """The lengths of g's cycles, longest first."""
    seen = [False] * len(g)
    out = []
    for s in range(len(g)):
        if not seen[s]:
            k, t = 0, s
            while not seen[t]:
                seen[t] = True
                t = g[t]
                k += 1
            out.append(k)
    return sorted(out, reverse=True)
