"""Frame registration (S1): the similarity transform between two frames by Fourier–Mellin.

Convention, used everywhere: the content of frame A appears in frame B rotated by
``rotation_deg`` (counter-clockwise as seen on screen, x right, y down), scaled by
``scale`` about the image centre, then moved by (``dx_px``, ``dy_px``) — i.e. B is
``cv2.warpAffine(A, M)`` with ``M = cv2.getRotationMatrix2D(centre, rotation_deg, scale)``
and ``M[:, 2] += (dx_px, dy_px)``.

Method: both frames are apodised (Hann window); the magnitudes of their spectra (which do
not depend on the shift) are high-pass filtered and resampled to log-polar coordinates,
where rotation and scale become a shift, found by phase correlation (restricted to the
prior's window when one is given).  The spectrum's 180° symmetry leaves two candidate
rotations; each is undone on B and the translation found by phase correlation; the one
with the sharper peak wins.  The confidence is the peak-to-sidelobe ratio of that last
correlation divided by 25 (a clear match reads about 1 or more, unrelated frames about 0.2);
below ``min_confidence`` the registration fails (`RegistrationFailed`)
instead of returning garbage.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


class RegistrationFailed(Exception):
    """No trustworthy transform between the two frames."""


@dataclass(frozen=True)
class Similarity:
    rotation_deg: float
    scale: float
    dx_px: float
    dy_px: float
    confidence: float

    def matrix(self, centre: tuple[float, float]) -> np.ndarray:
        """The 2x3 affine matrix that maps A's pixel coordinates to B's."""
        m = cv2.getRotationMatrix2D(centre, self.rotation_deg, self.scale)
        m[:, 2] += (self.dx_px, self.dy_px)
        return m


def _gray(img: np.ndarray) -> np.ndarray:
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    return img.astype(np.float32)


def _phase_correlation(a: np.ndarray, b: np.ndarray, allowed: np.ndarray | None = None) -> tuple[float, float, float]:
    """Shift (dx, dy) that moves ``a`` onto ``b``, and the peak's share of the correlation energy."""
    fa, fb = np.fft.fft2(a), np.fft.fft2(b)
    cross = fb * np.conj(fa)
    cross /= np.abs(cross) + 1e-12
    corr = np.real(np.fft.ifft2(cross))
    corr = np.fft.fftshift(corr)
    search = corr if allowed is None else np.where(allowed, corr, -np.inf)
    py, px = np.unravel_index(int(np.argmax(search)), corr.shape)
    h, w = corr.shape
    # Sub-pixel: a parabola through the peak and its neighbours on each axis.
    def refine(c_m, c_0, c_p):
        d = c_m - 2 * c_0 + c_p
        return 0.0 if abs(d) < 1e-12 else 0.5 * (c_m - c_p) / d
    sx = refine(corr[py, (px - 1) % w], corr[py, px], corr[py, (px + 1) % w])
    sy = refine(corr[(py - 1) % h, px], corr[py, px], corr[(py + 1) % h, px])
    # Confidence: the peak's height above the correlation surface's spread (peak-to-sidelobe ratio),
    # scaled so a clear match reads about 1 and noise about 0.2.
    rest = corr.copy()
    rest[max(py - 5, 0):py + 6, max(px - 5, 0):px + 6] = np.nan
    psr = (corr[py, px] - np.nanmean(rest)) / (np.nanstd(rest) + 1e-12)
    return px + sx - w // 2, py + sy - h // 2, float(psr / 25.0)


def _log_polar_spectrum(img: np.ndarray, n_angle: int, n_radius: int) -> tuple[np.ndarray, float]:
    f = np.fft.fftshift(np.abs(np.fft.fft2(img)))
    h, w = f.shape
    # High-pass emphasis (as in Reddy & Chatterji): suppress the low frequencies that dominate the magnitude.
    yy, xx = np.meshgrid(np.linspace(-0.5, 0.5, h, endpoint=False), np.linspace(-0.5, 0.5, w, endpoint=False),
                         indexing="ij")
    x = np.cos(np.pi * xx) * np.cos(np.pi * yy)
    f = f * (1.0 - x) * (2.0 - x)
    f = np.log1p(f).astype(np.float32)
    max_r = min(h, w) / 2.0
    lp = cv2.warpPolar(f, (n_radius, n_angle), (w / 2.0, h / 2.0), max_r,
                       cv2.WARP_POLAR_LOG + cv2.INTER_LINEAR + cv2.WARP_FILL_OUTLIERS)
    return lp, max_r


def _square(img: np.ndarray) -> np.ndarray:
    h, w = img.shape
    n = max(h, w)
    out = np.zeros((n, n), np.float32)
    y0, x0 = (n - h) // 2, (n - w) // 2
    out[y0:y0 + h, x0:x0 + w] = img
    return out


def register(a: np.ndarray, b: np.ndarray, rotation_prior_deg: float | None = None, rotation_tol_deg: float = 10.0,
             scale_prior: float | None = None, scale_tol: float = 0.1, min_confidence: float = 0.4,
             n_angle: int = 720, n_radius: int = 512, refine: int = 1) -> Similarity:
    """Register ``b`` against ``a`` (same size); see the module docstring for the convention."""
    ga, gb = _gray(a), _gray(b)
    if ga.shape != gb.shape:
        raise ValueError(f"frames must be the same size, got {ga.shape} and {gb.shape}")
    h, w = ga.shape
    win = cv2.createHanningWindow((w, h), cv2.CV_32F)
    wa, wb = (ga - ga.mean()) * win, (gb - gb.mean()) * win
    # A square spectrum samples every direction alike; a non-square one would distort the scale.
    lpa, max_r = _log_polar_spectrum(_square(wa), n_angle, n_radius)
    lpb, _ = _log_polar_spectrum(_square(wb), n_angle, n_radius)
    log_base = math.log(max_r) / n_radius

    allowed = None
    if rotation_prior_deg is not None or scale_prior is not None:
        ang = (np.arange(n_angle) - n_angle // 2) * 360.0 / n_angle
        rad = (np.arange(n_radius) - n_radius // 2) * log_base
        ok_a = np.ones(n_angle, bool)
        ok_r = np.ones(n_radius, bool)
        if rotation_prior_deg is not None:
            # The spectrum cannot tell theta from theta + 180: the window is taken modulo 180.
            d = (-ang - rotation_prior_deg + 90.0) % 180.0 - 90.0
            ok_a = np.abs(d) <= rotation_tol_deg
        if scale_prior is not None:
            ok_r = np.abs(-rad - math.log(scale_prior)) <= math.log1p(scale_tol)   # content scale s: spectrum 1/s
        allowed = ok_a[:, None] & ok_r[None, :]
    dr, dtheta, _ = _phase_correlation(lpa, lpb, allowed)
    # A rotation of the content by +theta (CCW on screen) rotates the spectrum the same way; warpPolar's
    # angle axis runs clockwise on screen, so the shift along it is minus the rotation.
    rotation = -dtheta * 360.0 / n_angle
    scale = math.exp(-dr * log_base)   # the content grows by s, its spectrum shrinks by s
    centre = ((w - 1) / 2.0, (h - 1) / 2.0)
    for _ in range(refine):
        # Undo the estimate on B and measure what is left: the residual is small, so the
        # log-polar samples line up better and the estimate sharpens.
        inv = cv2.invertAffineTransform(cv2.getRotationMatrix2D(centre, rotation, scale))
        back = cv2.warpAffine(gb, inv, (w, h), flags=cv2.INTER_LINEAR)
        lpr, _ = _log_polar_spectrum(_square((back - back.mean()) * win), n_angle, n_radius)
        ddr, ddt, _ = _phase_correlation(lpa, lpr)
        if abs(ddt) * 360.0 / n_angle > 5.0 or abs(ddr * log_base) > 0.05:
            break   # not a small residual: keep the first estimate (the candidates below still compete)
        rotation += -ddt * 360.0 / n_angle
        scale *= math.exp(-ddr * log_base)
    best: Similarity | None = None
    for rot in (rotation, rotation + 180.0):
        rot = (rot + 180.0) % 360.0 - 180.0
        if rotation_prior_deg is not None and abs((rot - rotation_prior_deg + 180.0) % 360.0 - 180.0) > rotation_tol_deg:
            continue
        # Undo rotation and scale on B, then the remaining shift is a pure translation.
        m = cv2.getRotationMatrix2D(centre, rot, scale)
        inv = cv2.invertAffineTransform(m)
        b_back = cv2.warpAffine(gb, inv, (w, h), flags=cv2.INTER_LINEAR)
        mask = cv2.warpAffine(np.ones_like(gb), inv, (w, h), flags=cv2.INTER_NEAREST)
        wwin = win * mask
        tx, ty, peak = _phase_correlation((ga - ga.mean()) * wwin, (b_back - b_back.mean()) * wwin)
        # b_back = A shifted by (tx, ty) in A's frame; in B's frame that shift is scaled and rotated.
        shift_b = m[:, :2] @ np.array([tx, ty])
        cand = Similarity(rot, scale, float(shift_b[0]), float(shift_b[1]), peak)
        if best is None or cand.confidence > best.confidence:
            best = cand
    if best is None or best.confidence < min_confidence:
        raise RegistrationFailed(f"no trustworthy transform (confidence {0.0 if best is None else best.confidence:.3f} "
                                 f"< {min_confidence})")
    return best
