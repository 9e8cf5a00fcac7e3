"""The S11 estimator: r_hat = sum a_i r'_i with a_i = (1/d_i) / sum_j (1/d_j).

This is the minimum-variance unbiased linear combination of independent measurements of
the same quantity with noise variances d_i; the fused variance is 1 / sum_j (1/d_j).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def inverse_variance_weights(variances: Sequence[float]) -> np.ndarray:
    d = np.asarray(variances, dtype=float)
    if d.size == 0 or np.any(~np.isfinite(d)) or np.any(d <= 0):
        raise ValueError(f"variances must be finite and > 0, got {list(variances)}")
    inv = 1.0 / d
    return inv / inv.sum()


def fuse(values: Sequence[Sequence[float]] | Sequence[float], variances: Sequence[float]) -> tuple[np.ndarray, float]:
    """Fuse measurements ``values[i]`` (scalars or vectors) with variances ``variances[i]``.

    Returns the estimate and its variance.
    """
    a = inverse_variance_weights(variances)
    r = np.asarray(values, dtype=float)
    if r.shape[0] != a.size:
        raise ValueError(f"{r.shape[0]} measurements but {a.size} variances")
    estimate = np.tensordot(a, r, axes=1)
    return estimate, float(1.0 / np.sum(1.0 / np.asarray(variances, dtype=float)))
