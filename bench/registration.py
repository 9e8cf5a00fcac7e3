"""Registration speed (S1): 512x512 frame pairs per second on one core.

Pairs are cut from the real orthophoto (``../shared/data/aerial``) when it is there, else
from the simulator's ground texture, with a known rotation (±20°), scale (0.9–1.1) and
shift.  Beside ours, in the same run: a plain ``cv2.phaseCorrelate`` (translation only)
and the ``imreg_dft`` package (full similarity), when it is installed (``.[bench]``).
"""
from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np

from fleetd.mapping.registration import register

SIZE = 512
ORTHO = Path(__file__).resolve().parents[1].parent / "shared/data/aerial/brighton_beach_orthophoto_preview.jpg"


def _source() -> tuple[np.ndarray, str]:
    img = cv2.imread(str(ORTHO), cv2.IMREAD_GRAYSCALE) if ORTHO.exists() else None
    if img is not None:
        return img, "orthophoto"
    from sim_backends.models.nadir_camera import GroundTexture

    tex = GroundTexture((0.0, 0.0, 120.0, 120.0), 0.1, np.random.default_rng(3)).image
    return cv2.cvtColor(tex, cv2.COLOR_BGR2GRAY), "simulator ground texture"


def make_pairs(n: int, rng: np.random.Generator) -> tuple[list[tuple[np.ndarray, np.ndarray]], str]:
    src, name = _source()
    pad = SIZE // 8   # the orthophoto has few 768² cuts without blank margins; 640² ones are plenty
    big_n = SIZE + 2 * pad
    pairs = []
    while len(pairs) < n:
        x0 = int(rng.integers(0, src.shape[1] - big_n))
        y0 = int(rng.integers(0, src.shape[0] - big_n))
        big = src[y0:y0 + big_n, x0:x0 + big_n]
        if (big > 240).mean() > 0.05:
            continue   # blank outside the surveyed area
        c = ((big_n - 1) / 2, (big_n - 1) / 2)
        m = cv2.getRotationMatrix2D(c, float(rng.uniform(-20, 20)), float(rng.uniform(0.9, 1.1)))
        m[:, 2] += rng.uniform(-20, 20, 2)
        warped = cv2.warpAffine(big, m, (big_n, big_n))
        pairs.append((big[pad:pad + SIZE, pad:pad + SIZE].astype(np.float32),
                      warped[pad:pad + SIZE, pad:pad + SIZE].astype(np.float32)))
    return pairs, name


def _rate(fn, pairs, repeats: int = 2) -> float:
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        for a, b in pairs:
            fn(a, b)
        best = max(best, len(pairs) / (time.perf_counter() - t0))
    return best


def run(n_pairs: int = 30) -> list[dict]:
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)   # "on one core"
    try:
        pairs, name = make_pairs(n_pairs, np.random.default_rng(1))
        win = cv2.createHanningWindow((SIZE, SIZE), cv2.CV_32F)
        ours = _rate(lambda a, b: register(a, b, min_confidence=0.0), pairs)
        ours_prior = _rate(lambda a, b: register(a, b, rotation_prior_deg=0.0, rotation_tol_deg=25.0, scale_prior=1.0,
                                                 scale_tol=0.15, min_confidence=0.0), pairs)
        phase = _rate(lambda a, b: cv2.phaseCorrelate(a, b, win), pairs)
        try:
            import imreg_dft

            ird = _rate(lambda a, b: imreg_dft.similarity(a, b), pairs[:10], repeats=1)
        except ImportError:
            ird = None
    finally:
        cv2.setNumThreads(threads)
    rows = [
        {"figure": f"Fourier-Mellin registration, 512x512 pairs ({name}), no prior",
         "value": round(ours, 1), "unit": "pairs/s", "target": ">= 30",
         "reference": "cv2.phaseCorrelate (translation only)", "reference_value": round(phase, 1),
         "ratio": round(ours / phase, 3)},
        {"figure": "Fourier-Mellin registration, 512x512, with rotation and scale priors (one candidate)",
         "value": round(ours_prior, 1), "unit": "pairs/s", "target": ">= 30",
         "reference": "cv2.phaseCorrelate (translation only)", "reference_value": round(phase, 1),
         "ratio": round(ours_prior / phase, 3)},
    ]
    rows.append({"figure": "Fourier-Mellin registration, 512x512, no prior, against imreg_dft",
                 "value": round(ours, 1), "unit": "pairs/s", "target": "",
                 "reference": "imreg_dft.similarity (full similarity)" + ("" if ird else ": not installed"),
                 "reference_value": None if ird is None else round(ird, 2),
                 "ratio": None if ird is None else round(ours / ird, 1)})
    return rows
