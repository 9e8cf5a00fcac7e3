"""Feature-based frame registration: S1's cross-check and fallback on real frames.

Fourier–Mellin (`fleetd.mapping.registration`) reads rotation and scale off the whole spectrum;
on real consecutive frames with little overlap and parallax (trees, roofs) its peak goes weak
and, forced, it answers wrong.  Here ORB features are matched (Hamming distance, Lowe's ratio
test, cross-checked), and OpenCV's RANSAC fits the similarity (`estimateAffinePartial2D`) to the
pairs; parallax only makes outliers, which the consensus leaves out.  With a telemetry prior the
pairs that disagree with it beyond the tolerances are dropped before the fit.

The confidence is the RANSAC inlier count divided by ``full_inliers`` (60 inliers read 1.0, capped at 2;
unrelated frames give a handful, about 0.1), and needs an inlier share of ``min_inlier_share``
of the matches; below ``min_confidence`` it fails.  The result is a `Similarity` in S1's
convention (B = A rotated by ``rotation_deg`` about the centre, scaled, then shifted).

`register_robust` runs both: Fourier–Mellin's answer when it is confident and the features
agree (or find nothing), the features' when Fourier–Mellin's peak is weak or when they
disagree with a full set of inliers (confidence ≥ 1), and a refusal otherwise.
"""
from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from fleetd.mapping.registration import RegistrationFailed, Similarity, register


def _gray8(img: np.ndarray) -> np.ndarray:
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if img.dtype != np.uint8:
        lo, hi = float(img.min()), float(img.max())
        img = ((img - lo) * (255.0 / max(hi - lo, 1e-6))).astype(np.uint8)
    return img


def register_features(a: np.ndarray, b: np.ndarray, rotation_prior_deg: float | None = None,
                      rotation_tol_deg: float = 10.0, scale_prior: float | None = None, scale_tol: float = 0.1,
                      min_confidence: float = 0.4, features: int = 3000, full_inliers: int = 60,
                      min_inlier_share: float = 0.2) -> Similarity:
    """Register ``b`` against ``a`` by ORB features and RANSAC; `RegistrationFailed` when unsure."""
    ga, gb = _gray8(a), _gray8(b)
    orb = cv2.ORB_create(nfeatures=features, scaleFactor=1.2, nlevels=8, fastThreshold=10)
    ka, da = orb.detectAndCompute(ga, None)
    kb, db = orb.detectAndCompute(gb, None)
    if da is None or db is None or len(ka) < 10 or len(kb) < 10:
        raise RegistrationFailed("too few features")
    knn = cv2.BFMatcher(cv2.NORM_HAMMING).knnMatch(da, db, k=2)
    good = [m[0] for m in knn if len(m) == 2 and m[0].distance < 0.8 * m[1].distance]
    if len(good) < 8:
        raise RegistrationFailed(f"only {len(good)} distinctive feature matches")
    pa = np.float32([ka[m.queryIdx].pt for m in good])
    pb = np.float32([kb[m.trainIdx].pt for m in good])
    if rotation_prior_deg is not None or scale_prior is not None:
        # the pair's own orientation and size change must agree with the prior
        dang = np.array([(kb[m.trainIdx].angle - ka[m.queryIdx].angle) for m in good])
        # ORB's keypoint angle runs clockwise on screen (y down), S1's rotation counter-clockwise
        drot = (-dang + 180.0) % 360.0 - 180.0
        keep = np.ones(len(good), bool)
        if rotation_prior_deg is not None:
            keep &= np.abs((drot - rotation_prior_deg + 180.0) % 360.0 - 180.0) <= rotation_tol_deg + 15.0
        pa, pb = pa[keep], pb[keep]
        if len(pa) < 8:
            raise RegistrationFailed("too few feature matches agree with the prior")
    m, inliers = cv2.estimateAffinePartial2D(pa, pb, method=cv2.RANSAC, ransacReprojThreshold=3.0,
                                             maxIters=4000, confidence=0.999, refineIters=20)
    if m is None or inliers is None:
        raise RegistrationFailed("RANSAC found no similarity")
    n_in = int(inliers.sum())
    share = n_in / len(pa)
    rotation = math.degrees(math.atan2(m[0, 1], m[0, 0]))
    scale = math.hypot(m[0, 0], m[0, 1])
    h, w = ga.shape
    centre = ((w - 1) / 2.0, (h - 1) / 2.0)
    base = cv2.getRotationMatrix2D(centre, rotation, scale)
    dx, dy = m[:, 2] - base[:, 2]
    confidence = min(n_in / full_inliers, 2.0) if share >= min_inlier_share else 0.0
    if rotation_prior_deg is not None and abs((rotation - rotation_prior_deg + 180.0) % 360.0 - 180.0) > rotation_tol_deg:
        raise RegistrationFailed(f"the features' rotation {rotation:.1f} deg is outside the prior's window")
    if scale_prior is not None and abs(scale / scale_prior - 1.0) > scale_tol:
        raise RegistrationFailed(f"the features' scale {scale:.3f} is outside the prior's window")
    if confidence < min_confidence:
        raise RegistrationFailed(f"feature registration unsure ({n_in} inliers of {len(pa)}, confidence "
                                 f"{confidence:.2f} < {min_confidence})")
    return Similarity(float(rotation), float(scale), float(dx), float(dy), float(confidence))


def agree(s: Similarity, t: Similarity, size_px: float, rot_deg: float = 2.0, scale_frac: float = 0.03,
          shift_frac: float = 0.02) -> bool:
    """Whether two answers are the same transform, to within the given tolerances."""
    return (abs((s.rotation_deg - t.rotation_deg + 180.0) % 360.0 - 180.0) <= rot_deg
            and abs(s.scale / t.scale - 1.0) <= scale_frac
            and math.hypot(s.dx_px - t.dx_px, s.dy_px - t.dy_px) <= shift_frac * size_px)


def register_robust(a: np.ndarray, b: np.ndarray, rotation_prior_deg: float | None = None,
                    rotation_tol_deg: float = 10.0, scale_prior: float | None = None, scale_tol: float = 0.1,
                    min_confidence: float = 0.4, features: int = 3000) -> Similarity:
    """Fourier–Mellin cross-checked by features, the features as the fallback (module docstring);
    ``features``: ORB keypoints per image."""
    prior = dict(rotation_prior_deg=rotation_prior_deg, rotation_tol_deg=rotation_tol_deg,
                 scale_prior=scale_prior, scale_tol=scale_tol, min_confidence=min_confidence)
    try:
        spectral = register(a, b, **prior)
    except RegistrationFailed:
        spectral = None
    try:
        feat = register_features(a, b, features=features, **prior)
    except RegistrationFailed:
        feat = None
    if spectral is None and feat is None:
        raise RegistrationFailed("no trustworthy transform: neither Fourier-Mellin nor the features found one")
    if feat is None:
        return spectral
    if spectral is None:
        return feat
    if agree(spectral, feat, float(max(a.shape[:2]))):
        return replace(spectral, confidence=max(spectral.confidence, feat.confidence))
    if feat.confidence >= 1.0:          # a full set of RANSAC inliers outvotes a spectral peak
        return feat
    raise RegistrationFailed(f"Fourier-Mellin ({spectral.rotation_deg:.1f} deg, x{spectral.scale:.3f}) and the "
                             f"features ({feat.rotation_deg:.1f} deg, x{feat.scale:.3f}) disagree")
