import math

import numpy as np
import pytest

from sim_backends.models.kinematics import UnicycleLimits, UnicycleState, unicycle_step

LIM = UnicycleLimits(v_max=1.0, omega_max=1.0, accel=0.5, alpha=2.0)


def test_straight_line_and_acceleration_limit():
    s = UnicycleState(0, 0, 0)
    for _ in range(100):   # 1 s at 0.5 m/s^2 -> 0.5 m/s, 0.25 m
        s = unicycle_step(s, 5.0, 0.0, LIM, 0.01)
    assert s.v == pytest.approx(0.5)
    assert s.x == pytest.approx(0.25, abs=0.01) and s.y == 0.0


def test_speed_limits_are_never_exceeded():
    rng = np.random.default_rng(0)
    s = UnicycleState(0, 0, 0)
    for _ in range(2000):
        s = unicycle_step(s, rng.uniform(-5, 5), rng.uniform(-5, 5), LIM, 0.01)
        assert abs(s.v) <= LIM.v_max + 1e-12 and abs(s.omega) <= LIM.omega_max + 1e-12


def test_constant_turn_follows_the_exact_circle():
    lim = UnicycleLimits(1.0, 1.0, 1e9, 1e9)
    s = UnicycleState(0, 0, 0)
    steps = 1000
    for k in range(steps):   # v = 0.5, omega = 0.5 for 4*pi s: one full circle of radius 1 around (0, 1)
        s = unicycle_step(s, 0.5, 0.5, lim, 4 * math.pi / steps)
        if k == steps // 2 - 1:
            assert (s.x, s.y) == pytest.approx((0.0, 2.0), abs=1e-9)
    assert (s.x, s.y) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert abs(math.sin(s.yaw)) < 1e-9 and math.cos(s.yaw) > 0


def test_a_halt_brakes_at_the_braking_limits():
    lim = UnicycleLimits(v_max=1.0, omega_max=1.5, accel=1.0, alpha=4.0, brake=4.0, brake_alpha=12.0)
    moving = UnicycleState(0, 0, 0, v=1.0, omega=1.2)
    s, braking = moving, moving
    for k in range(1, 101):
        s = unicycle_step(s, 0.0, 0.0, lim, 0.01)
        braking = unicycle_step(braking, 0.0, 0.0, lim, 0.01, brake=True)
        if k == 25:     # 1 m/s at 4 m/s^2, 1.2 rad/s at 12 rad/s^2: at rest after 0.25 s
            assert braking.v == pytest.approx(0.0, abs=1e-9) and braking.omega == pytest.approx(0.0, abs=1e-9)
            assert s.v == pytest.approx(0.75)
    assert s.v == pytest.approx(0.0, abs=1e-9)          # at the comfortable limit it took the full second
