"""Fourier–Mellin registration (S1) against answers published by others and known synthetic transforms."""
import math

import cv2
import numpy as np
import pytest

from fleetd.mapping.registration import RegistrationFailed, register


def read(path):
    img = cv2.imread(str(path))
    assert img is not None, f"cannot read {path}"
    return img


def test_imreg_dft_translation(shared_data):
    s = register(read(shared_data / "registration/sample1.png"), read(shared_data / "registration/sample2.png"))
    assert abs(s.rotation_deg) < 0.2 and abs(s.scale - 1) < 0.003
    assert math.hypot(s.dx_px - 19, s.dy_px + 79) < 0.5


@pytest.mark.parametrize("a,b,rot,scale", [("sample3.png", "sample1.png", -30.0, 1.25),
                                           ("sample1.png", "sample3.png", 30.0, 0.8)])
def test_imreg_dft_rotation_and_scale(shared_data, a, b, rot, scale):
    s = register(read(shared_data / "registration" / a), read(shared_data / "registration" / b))
    assert abs(s.rotation_deg - rot) < 0.2
    assert abs(s.scale / scale - 1) < 0.003


def test_real_consecutive_drone_frames_with_the_heading_prior(shared_data):
    a, b = read(shared_data / "aerial/DJI_0025_1000px.jpg"), read(shared_data / "aerial/DJI_0026_1000px.jpg")
    s = register(a, b, rotation_prior_deg=0.0, rotation_tol_deg=5.0)
    assert abs(s.rotation_deg) < 1.0
    assert math.hypot(s.dx_px + 13, s.dy_px + 208) < 5.0


def test_synthetic_cuts_of_the_orthophoto(shared_data):
    ortho = read(shared_data / "aerial/brighton_beach_orthophoto_preview.jpg")
    rng = np.random.default_rng(42)
    errors, size, pad = [], 400, 100
    while len(errors) < 50:
        x0 = int(rng.integers(pad, ortho.shape[1] - size - pad))
        y0 = int(rng.integers(pad, ortho.shape[0] - size - pad))
        big = ortho[y0 - pad:y0 + size + pad, x0 - pad:x0 + size + pad]
        if (big > 240).all(axis=2).mean() > 0.05:
            continue   # white outside the surveyed area: not a fair cut
        rot, sc = rng.uniform(-30, 30), rng.uniform(0.8, 1.25)
        dx, dy = rng.uniform(-30, 30, 2)
        c = ((big.shape[1] - 1) / 2, (big.shape[0] - 1) / 2)
        m = cv2.getRotationMatrix2D(c, rot, sc)
        m[:, 2] += (dx, dy)
        warped = cv2.warpAffine(big, m, (big.shape[1], big.shape[0]), flags=cv2.INTER_LINEAR)
        a, b = big[pad:pad + size, pad:pad + size], warped[pad:pad + size, pad:pad + size]
        gain, offset = rng.uniform(0.7, 1.3), rng.uniform(-20, 20)
        b = np.clip(b * gain + offset + rng.normal(0, 4, b.shape), 0, 255).astype(np.uint8)
        try:
            s = register(a, b)
        except RegistrationFailed:
            errors.append(None)   # a refusal is allowed; a wrong answer is not
            continue
        e = (abs(s.rotation_deg - rot), abs(s.scale / sc - 1), math.hypot(s.dx_px - dx, s.dy_px - dy))
        assert e[0] < 1.0 and e[1] < 0.01 and e[2] < 3.0, f"a wrong answer reported as success: {e}"
        errors.append(e)
    ok = np.array([e for e in errors if e is not None])
    assert len(ok) >= 45
    med = np.median(ok, axis=0)
    assert med[0] <= 0.2 and med[1] <= 0.003 and med[2] <= 0.5, med


def test_unrelated_frames_fail_instead_of_returning_garbage(shared_data):
    a = read(shared_data / "aerial/DJI_0025_1000px.jpg")
    noise = np.random.default_rng(0).integers(0, 255, a.shape, dtype=np.uint8)
    with pytest.raises(RegistrationFailed):
        register(a, noise)


def test_sizes_must_match():
    with pytest.raises(ValueError, match="same size"):
        register(np.zeros((10, 10), np.uint8), np.zeros((10, 12), np.uint8))


def test_the_register_command(shared_data, tmp_path):
    import json
    import subprocess
    import sys

    d = shared_data / "registration"
    out = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "map", "register", str(d / "sample3.png"),
                          str(d / "sample1.png")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert set(r) == {"rotation_deg", "scale", "dx_px", "dy_px", "confidence"}
    assert abs(r["rotation_deg"] + 30) < 0.2 and abs(r["scale"] / 1.25 - 1) < 0.003
    out = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "map", "register", str(tmp_path / "none.jpg"),
                          str(d / "sample1.png")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "cannot read image" in out.stderr
    noise = tmp_path / "noise.png"
    cv2.imwrite(str(noise), np.random.default_rng(0).integers(0, 255, (300, 400, 3), dtype=np.uint8))
    out = subprocess.run([sys.executable, "-m", "fleetd.cli.main", "map", "register", str(d / "sample1.png"), str(noise)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 1 and "no trustworthy transform" in out.stderr
