"""Feature-based registration (S1's cross-check and fallback) on the real DJI pair and on pairs
cut from the real orthophoto with little overlap, perspective and parallax-like distortion."""
import math

import cv2
import numpy as np
import pytest

from fleetd.mapping.feature_registration import register_features, register_robust
from fleetd.mapping.registration import RegistrationFailed, register


def read(path):
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert img is not None, path
    return img


def cut_pair(ortho, rng, overlap, size=400):
    """A from the orthophoto; B the same ground turned (±15°), scaled (±8 %), moved so that
    ``overlap`` of it is shared, then seen in perspective (corners off by up to 1.5 %) and with a
    smooth displacement of up to 4 px (what parallax does to trees and roofs).  Returns A, B and
    the similarity (rotation deg, scale, dx, dy) that took A to B before the distortions."""
    rot, sc = rng.uniform(-15, 15), rng.uniform(0.92, 1.08)
    shift, ang = size * (1 - overlap), rng.uniform(0, 2 * math.pi)
    x0 = int(rng.integers(300, ortho.shape[1] - size - 300))
    y0 = int(rng.integers(300, ortho.shape[0] - size - 300))
    a = ortho[y0:y0 + size, x0:x0 + size]
    m = cv2.getRotationMatrix2D(((size - 1) / 2, (size - 1) / 2), rot, sc)
    dx, dy = shift * math.cos(ang), shift * math.sin(ang)
    m[:, 2] += (dx, dy)
    b = cv2.warpAffine(ortho, m @ np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1]], float), (size, size))
    src = np.float32([[0, 0], [size, 0], [size, size], [0, size]])
    dst = src + rng.uniform(-0.015, 0.015, (4, 2)).astype(np.float32) * size
    b = cv2.warpPerspective(b, cv2.getPerspectiveTransform(src, dst), (size, size))
    fx, fy = (cv2.GaussianBlur(rng.normal(0, 1, (size, size)).astype(np.float32), (0, 0), 25) for _ in range(2))
    fx, fy = fx * 4 / np.abs(fx).max(), fy * 4 / np.abs(fy).max()
    gx, gy = np.meshgrid(np.arange(size, dtype=np.float32), np.arange(size, dtype=np.float32))
    return a, cv2.remap(b, gx + fx, gy + fy, cv2.INTER_LINEAR), (rot, sc, dx, dy)


def outcome(fn, a, b, truth):
    rot, sc, dx, dy = truth
    try:
        s = fn(a, b, rotation_prior_deg=0.0, rotation_tol_deg=20.0, scale_prior=1.0, scale_tol=0.12)
    except RegistrationFailed:
        return "refused"
    if abs(s.rotation_deg - rot) > 5 or abs(s.scale / sc - 1) > 0.08:
        return "gross"
    right = abs(s.rotation_deg - rot) < 1.5 and abs(s.scale / sc - 1) < 0.03 and math.hypot(s.dx_px - dx, s.dy_px - dy) < 12
    return "right" if right else "near"


@pytest.fixture
def cuts(shared_data):
    ortho = read(shared_data / "aerial/brighton_beach_orthophoto_preview.jpg")
    rng = np.random.default_rng(5)
    return {ov: [cut_pair(ortho, rng, ov) for _ in range(16)] for ov in (0.6, 0.25)}


def test_features_agree_with_fourier_mellin_on_the_real_dji_pair(shared_data):
    a, b = read(shared_data / "aerial/DJI_0025_1000px.jpg"), read(shared_data / "aerial/DJI_0026_1000px.jpg")
    f = register_features(a, b, rotation_prior_deg=0.0, rotation_tol_deg=5.0)
    assert abs(f.rotation_deg) < 1.0 and abs(f.scale - 1.0) < 0.02
    assert math.hypot(f.dx_px + 13, f.dy_px + 208) < 5.0 and f.confidence >= 1.0
    r = register_robust(a, b, rotation_prior_deg=0.0, rotation_tol_deg=5.0)
    assert math.hypot(r.dx_px + 13, r.dy_px + 208) < 5.0


def test_robust_registration_answers_where_fourier_mellin_cannot(cuts):
    spectral = [outcome(register, a, b, t) for a, b, t in cuts[0.6]]
    robust = [outcome(register_robust, a, b, t) for a, b, t in cuts[0.6]]
    assert "gross" not in robust
    assert robust.count("right") >= 14, robust                     # of 16, at 60 % overlap
    assert robust.count("right") > spectral.count("right"), (robust, spectral)


def test_at_a_quarter_overlap_features_answer_or_refuse_never_grossly_wrong(cuts):
    feats = [outcome(register_features, a, b, t) for a, b, t in cuts[0.25]]
    assert "gross" not in feats
    assert feats.count("right") >= 8, feats
    assert [outcome(register, a, b, t) for a, b, t in cuts[0.25]].count("gross") == 0   # it refuses


def test_unrelated_frames_are_refused(shared_data):
    a = read(shared_data / "aerial/DJI_0025_1000px.jpg")
    noise = np.random.default_rng(0).integers(0, 255, a.shape, dtype=np.uint8)
    with pytest.raises(RegistrationFailed):
        register_features(a, noise)
    with pytest.raises(RegistrationFailed):
        register_robust(a, noise)
