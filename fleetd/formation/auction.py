"""Slot assignment by the auction algorithm (S10): the permutation that minimises
Σ_i ‖r_i − r′_σ(i)‖² (robots' positions to target slots), or any square cost matrix.

Bertsekas's forward auction, Gauss–Seidel form, with ε-scaling: robots bid for slots at
prices; a robot bids for its best slot (cost plus price lowest) and raises that slot's price
by the margin over its second best plus ε, taking it from its holder.  Each phase ends with
every robot holding a slot, and the assignment is then within n·ε of the optimum
(ε-complementary slackness); prices carry over to the next phase with ε divided by
``theta``.  On integer costs a last phase with ε < 1/n makes it exactly optimal; on real
costs the last ε is ``rel_tol`` of the cost range over n, so the total is within ``rel_tol``
of that range of the optimum.  Compiled with numba (the station runs it; boards do not).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _auction(benefit, eps, eps_final, theta):
    n = benefit.shape[0]
    prices = np.zeros(n)
    owner = np.full(n, -1, np.int64)       # slot -> robot
    holds = np.full(n, -1, np.int64)       # robot -> slot
    stack = np.empty(n, np.int64)
    bids = 0
    while True:
        owner[:] = -1
        holds[:] = -1
        for i in range(n):
            stack[i] = n - 1 - i
        top = n
        while top > 0:
            top -= 1
            i = stack[top]
            best, second, bj = -np.inf, -np.inf, -1
            for j in range(n):
                v = benefit[i, j] - prices[j]
                if v > best:
                    second = best
                    best, bj = v, j
                elif v > second:
                    second = v
            if second == -np.inf:          # a single slot
                second = best
            prices[bj] += best - second + eps
            bids += 1
            prev = owner[bj]
            if prev >= 0:
                holds[prev] = -1
                stack[top] = prev
                top += 1
            owner[bj] = i
            holds[i] = bj
        if eps <= eps_final:
            return holds, bids
        eps = max(eps / theta, eps_final)


def auction(cost, theta: float = 5.0, rel_tol: float = 1e-9) -> tuple[np.ndarray, int]:
    """(slot of each robot, bids made) minimising the total of ``cost`` (n x n, finite)."""
    c = np.asarray(cost, float)
    if c.ndim != 2 or c.shape[0] != c.shape[1]:
        raise ValueError(f"the cost matrix must be square, got shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError("the cost matrix must be finite")
    n = c.shape[0]
    if n == 0:
        return np.zeros(0, np.int64), 0
    span = float(c.max() - c.min())
    if np.all(c == np.round(c)):
        eps_final = 1.0 / (n + 1)          # integer costs: exactly optimal
    else:
        eps_final = max(span, 1e-300) * rel_tol / n
    eps0 = max(span / 4.0, eps_final)
    holds, bids = _auction(-c, eps0, eps_final, float(theta))
    return holds, int(bids)


def warm_up() -> None:
    """Compile the auction's kernel now: numba compiles it on first use (about 0.3 s here, more on
    a board or a busy machine), which would otherwise stall the station's first re-form for
    longer than its commands live."""
    auction(np.array([[0.0, 1.0], [1.0, 0.5]]))


def assign_slots(positions, slots) -> tuple[np.ndarray, float]:
    """(slot index of each robot, Σ squared distances), robots at ``positions`` (n x 2, m) to
    ``slots`` (n x 2, m)."""
    p, s = np.asarray(positions, float), np.asarray(slots, float)
    if p.shape != s.shape or p.ndim != 2:
        raise ValueError(f"positions {p.shape} and slots {s.shape} must both be (n, 2)")
    cost = ((p[:, None, :] - s[None, :, :]) ** 2).sum(axis=2)
    holds, _ = auction(cost)
    return holds, float(cost[np.arange(len(p)), holds].sum())
