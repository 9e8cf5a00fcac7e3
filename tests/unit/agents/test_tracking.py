"""Tracking laws (S8): the thesis's Lyapunov law and Kanayama's, as properties and on the thesis's Fig. 5."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents.control import MotionLimits, SlotReference, make_controller
from agents.control.tracking import (
    KanayamaTracking,
    LyapunovTracking,
    settling_time,
    simulate_tracking,
    tracking_errors,
)
from agents.geometry import Pose

ROOT = Path(__file__).resolve().parents[3]


def test_errors_are_in_the_robot_frame():
    e = tracking_errors(Pose(1.0, 1.0, math.pi / 2), Pose(1.0, 3.0, math.pi / 2 + 0.2))
    assert e == pytest.approx((2.0, 0.0, 0.2))   # 2 m straight ahead
    e = tracking_errors(Pose(0.0, 0.0, 0.0), Pose(0.0, -1.0, math.pi))
    assert e[:2] == pytest.approx((0.0, -1.0)) and abs(e[2]) == pytest.approx(math.pi)   # 1 m to the right


def test_the_thesis_law_as_printed():
    law = LyapunovTracking(k1=3.0, k2=1.5)
    v, w = law.command((0.5, -0.2, 0.3), v_ref=0.4, omega_ref=0.1)
    assert v == pytest.approx(0.4 * math.cos(0.3) + 3.0 * 0.5)
    assert w == pytest.approx(0.1 + 2.0 * 0.4 * -0.2 * math.sin(0.3) / 0.3)
    assert law.command((0.0, 0.1, 0.0), 0.4, 0.0)[1] == pytest.approx(2.0 * 0.4 * 0.1)   # sin(e)/e -> 1
    with pytest.raises(ValueError):
        LyapunovTracking(k1=0.0)


@pytest.mark.parametrize("law", [LyapunovTracking(3.0, 3.0), LyapunovTracking(1.0, 4.0), KanayamaTracking(3.0, 3.0, 3.0)],
                         ids=["s8_k3", "s8_k1_4", "kanayama"])
def test_lyapunov_function_never_increases(law):
    rng = np.random.default_rng(11)
    for _ in range(20):
        robot = Pose(*rng.uniform(-2, 2, 2), rng.uniform(-math.pi, math.pi))
        run = simulate_tracking(law, robot, Pose(0.0, 0.0, rng.uniform(-math.pi, math.pi)), rng.uniform(0.1, 0.6),
                                rng.uniform(-0.3, 0.3), t_end_s=6.0, dt_s=0.002)
        v = np.array(run.lyapunov)
        # continuous-time dV/dt <= 0; the discrete steps may rise by the integration error only
        assert np.all(np.diff(v) <= 1e-6 * (1.0 + v[:-1])), float(np.max(np.diff(v)))
        assert v[-1] < v[0]


def test_controllers_are_chosen_by_name_with_gains_and_respect_limits():
    law = make_controller("s8_lyapunov", k1=2.0, k2=2.0)
    assert isinstance(law, LyapunovTracking) and law.k1 == 2.0
    v, w = make_controller("kanayama").compute(Pose(0, 0, 0), SlotReference(Pose(5.0, 5.0, 1.0), 0.5, 0.0),
                                               MotionLimits(1.0, 1.5))
    assert v == pytest.approx(1.0) and abs(w) <= 1.5


def test_fig5_reproduction_script(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "experiments/fig5_tracking.py"), "--out", str(tmp_path / "f.png")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert set(res) == {"s8_lyapunov", "kanayama"}
    for law in res.values():
        assert set(law["errors"]) == {"1s", "2s", "4s", "8s"}
    assert (tmp_path / "f.png").stat().st_size > 10_000
    # What the experiment shows (docs/tracking.md): the damped law settles, the printed one does not in 20 s.
    assert res["kanayama"]["settling_time_s"] is not None
    assert res["s8_lyapunov"]["settling_time_s"] is None


def test_settling_time():
    run = simulate_tracking(KanayamaTracking(), Pose(0.0, -0.5, 0.0), Pose(0.0, 0.0, 0.0), 0.5, 0.0, 10.0, 0.01)
    t = settling_time(run)
    assert t is not None and 0 < t < 10
    e = run.errors[int(t / 0.01) + 2]
    assert math.hypot(e[0], e[1]) <= 0.05 and abs(e[2]) <= 0.05
