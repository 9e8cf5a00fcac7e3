"""Registration speed (S1): 512x512 frame pairs per second on one core.

Pairs are cut from the real orthophoto (``../shared/data/aerial``) when it is there, else
from the simulator's ground texture, with a known rotation (±20°), scale (0.9–1.1) and
shift.  Beside ours, in the same run: a plain ``cv2.phaseCorrelate`` (translation only)
and the ``imreg_dft`` package (full similarity), when it is installed (``.[bench]``), timed
pair by pair beside ours; our answers are checked against the known transform.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import cv2
import numpy as np

from fleetd.mapping import registration
from fleetd.mapping.registration import RegistrationFailed, register

SIZE = 512
ORTHO = Path(__file__).resolve().parents[1].parent / "shared/data/aerial/brighton_beach_orthophoto_preview.jpg"


def _source() -> tuple[np.ndarray, str]:
    img = cv2.imread(str(ORTHO), cv2.IMREAD_GRAYSCALE) if ORTHO.exists() else None
    if img is not None:
        return img, "orthophoto"
    from sim_backends.models.nadir_camera import GroundTexture

    tex = GroundTexture((0.0, 0.0, 120.0, 120.0), 0.1, np.random.default_rng(3)).image
    return cv2.cvtColor(tex, cv2.COLOR_BGR2GRAY), "simulator ground texture"


def make_pairs(n: int, rng: np.random.Generator) -> tuple[list[tuple[np.ndarray, np.ndarray, tuple]], str]:
    """``n`` pairs (A, B, the truth: rotation deg, scale, dx px, dy px) in `register`'s convention."""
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
        rot, sc = float(rng.uniform(-20, 20)), float(rng.uniform(0.9, 1.1))
        m = cv2.getRotationMatrix2D(c, rot, sc)
        shift = rng.uniform(-20, 20, 2)
        m[:, 2] += shift
        warped = cv2.warpAffine(big, m, (big_n, big_n))
        pairs.append((big[pad:pad + SIZE, pad:pad + SIZE].astype(np.float32),
                      warped[pad:pad + SIZE, pad:pad + SIZE].astype(np.float32),
                      (rot, sc, float(shift[0]), float(shift[1]))))
    return pairs, name


def _wrong(s, truth) -> bool:
    """An answer off the truth by more than the tests' oracle allows (1°, 1 %, 3 px)."""
    rot, sc, dx, dy = truth
    return not (abs(s.rotation_deg - rot) < 1.0 and abs(s.scale / sc - 1.0) < 0.01
                and math.hypot(s.dx_px - dx, s.dy_px - dy) < 3.0)


def _summary(times_s: list[float]) -> tuple[float, float]:
    """Pairs a second at the median time of one pair, and at its 95th percentile."""
    t = np.array(times_s)
    return 1.0 / float(np.median(t)), 1.0 / float(np.percentile(t, 95))


class _TimedFFT:
    """`scipy.fft` as `fleetd.mapping.registration` calls it, adding up the seconds of each call."""

    def __init__(self, fft):
        self.fft, self.seconds = fft, 0.0

    def _timed(self, fn, *args, **kwargs):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        self.seconds += time.perf_counter() - t0
        return out

    def rfft2(self, *args, **kwargs):
        return self._timed(self.fft.rfft2, *args, **kwargs)

    def irfft2(self, *args, **kwargs):
        return self._timed(self.fft.irfft2, *args, **kwargs)


def fft_share(pairs) -> float:
    """The share of a registration's time (no prior) spent in its FFTs: one more pass over the
    pairs with the module's FFT calls timed (apart from the rate passes: the timing costs a little)."""
    timed = _TimedFFT(registration.sfft)
    registration.sfft = timed
    try:
        t0 = time.perf_counter()
        for a, b, _ in pairs:
            try:
                register(a, b)
            except RegistrationFailed:
                pass
        total = time.perf_counter() - t0
    finally:
        registration.sfft = timed.fft
    return timed.seconds / total


def run(n_pairs: int = 30, passes: int = 3) -> list[dict]:
    """Every method on the same pair, one after the other, pair by pair, ``passes`` times over
    (so a busy second loads all alike); ours with its default confidence threshold, every answer
    checked against the truth: a wrong one fails the row, a refusal is counted."""
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)   # "on one core"
    try:
        import imreg_dft
    except ImportError:
        imreg_dft = None
    prior = dict(rotation_prior_deg=0.0, rotation_tol_deg=25.0, scale_prior=1.0, scale_tol=0.15)
    times: dict[str, list[float]] = {"ours": [], "prior": [], "phase": [], "ird": []}
    wrong = {"ours": 0, "prior": 0}
    refused = {"ours": 0, "prior": 0}
    try:
        pairs, name = make_pairs(n_pairs, np.random.default_rng(1))
        win = cv2.createHanningWindow((SIZE, SIZE), cv2.CV_32F)
        register(pairs[0][0], pairs[0][1])           # first-call set-up (windows, filters) outside the timings
        for k in range(passes):
            for j, (a, b, truth) in enumerate(pairs):
                for method, kwargs in (("ours", {}), ("prior", prior)):
                    t0 = time.perf_counter()
                    try:
                        s = register(a, b, **kwargs)
                    except RegistrationFailed:
                        s = None
                    times[method].append(time.perf_counter() - t0)
                    if k == 0:
                        if s is None:
                            refused[method] += 1
                        elif _wrong(s, truth):
                            wrong[method] += 1
                t0 = time.perf_counter()
                cv2.phaseCorrelate(a, b, win)
                times["phase"].append(time.perf_counter() - t0)
                if imreg_dft is not None and k == 0 and j < 10:      # seconds a pair: ten, once
                    t0 = time.perf_counter()
                    imreg_dft.similarity(a, b)
                    times["ird"].append(time.perf_counter() - t0)
        share = fft_share(pairs)
    finally:
        cv2.setNumThreads(threads)
    phase, phase95 = _summary(times["phase"])
    rows = []
    for method, what in (("ours", "no prior"), ("prior", "with rotation and scale priors (one candidate)")):
        rate, rate95 = _summary(times[method])
        row = {"key": method, "figure": f"Fourier-Mellin registration, 512x512 pairs ({name}), {what}: pairs/s at the median "
                         f"(p95: {rate95:.1f}); {n_pairs} pairs x {passes} passes, interleaved; "
                         f"{refused[method]} refused, {wrong[method]} wrong",
               "value": round(rate, 1), "unit": "pairs/s", "target": ">= 60 (issue 19)",
               "reference": f"cv2.phaseCorrelate (translation only), median (p95 {phase95:.1f})",
               "reference_value": round(phase, 1), "ratio": round(rate / phase, 3)}
        if wrong[method]:
            row["failed"] = f"{wrong[method]} of {n_pairs} answers off the truth by more than 1°, 1 % or 3 px"
        rows.append(row)
    rows.append({"key": "fft_share", "figure": "Fourier-Mellin registration, 512x512, no prior: share of its time in its FFTs "
                           "(scipy.fft's real-input rfft2 / irfft2, float32)", "value": round(100.0 * share, 1),
                 "unit": "%", "target": "", "reference": "the registration's whole time (100 %)",
                 "reference_value": 100.0, "ratio": round(share, 3)})
    ird = _summary(times["ird"])[0] if times["ird"] else None
    rows.append({"key": "imreg_dft", "figure": "Fourier-Mellin registration, 512x512, no prior, against imreg_dft (10 pairs, its "
                           "answers not checked: another convention)",
                 "value": round(_summary(times["ours"])[0], 1), "unit": "pairs/s", "target": "",
                 "reference": "imreg_dft.similarity (full similarity)" + ("" if ird else ": not installed"),
                 "reference_value": None if ird is None else round(ird, 2),
                 "ratio": None if ird is None else round(_summary(times["ours"])[0] / ird, 1)})
    return rows
