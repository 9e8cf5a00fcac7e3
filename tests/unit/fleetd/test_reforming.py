"""Re-forming (S12): the thesis's yield rule as printed and CAPT's synchronised lines."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fleetd.formation.reforming import (
    ReformParams,
    capt_condition,
    capt_min_separation,
    guarded_steps,
    plan_reform,
    simulate_yield,
)
from fleetd.formation.shapes import SHAPES

ROOT = Path(__file__).resolve().parents[3]
P = ReformParams()


def test_two_robots_crossing_one_waits_until_the_other_has_passed():
    starts = np.array([[-3.0, 0.0], [0.0, -3.2]])
    goals = np.array([[3.0, 0.0], [0.0, 3.0]])
    p = ReformParams(safety_m=1.5)
    r = simulate_yield(starts, goals, p)
    assert r.arrived and not r.deadlock and r.collisions == 0 and r.min_separation_m >= 2 * p.radius_m
    assert r.time_s > 6.2 / p.speed_mps + 0.5             # one of them waited


def test_head_on_the_one_that_waits_stands_in_the_others_way():
    """Straight lines only: the robot that gives way waits on the other's line, which drives into it."""
    r = simulate_yield(np.array([[0.0, 0.0], [6.0, 0.2]]), np.array([[6.0, 0.0], [0.0, 0.2]]), P)
    assert r.collisions == 1 and r.min_separation_m < 2 * P.radius_m


def test_the_rule_as_printed_drives_into_a_robot_that_has_arrived():
    """Step 5 stops the robot nearer its slot; a robot that has arrived is nearest of all, so the
    other one keeps going, straight through it.  The rule is reproduced as printed and the
    collision is counted, not hidden."""
    starts = np.array([[0.0, 0.0], [4.0, 0.0]])
    goals = np.array([[8.0, 0.0], [4.0, 0.0]])          # robot 1 already sits on robot 0's line
    r = simulate_yield(starts, goals, P)
    assert r.collisions == 1 and r.min_separation_m < 2 * P.radius_m


def test_a_static_obstacle_on_the_line_makes_the_robot_wait_until_the_deadlock_is_called():
    box = np.array([[3.0, -1.0], [4.0, -1.0], [4.0, 1.0], [3.0, 1.0]])
    r = simulate_yield(np.array([[0.0, 0.0]]), np.array([[8.0, 0.0]]), P, obstacles=[box])
    assert r.deadlock and not r.arrived and r.collisions == 0


def test_capt_min_separation_is_the_exact_closest_approach():
    # two robots swapping along parallel lines 1 m apart pass each other at exactly 1 m
    s = np.array([[0.0, 0.0], [10.0, 1.0]])
    g = np.array([[10.0, 0.0], [0.0, 1.0]])
    assert capt_min_separation(s, g) == pytest.approx(1.0)
    # and dense sampling never finds less
    tau = np.linspace(0, 1, 10001)[:, None]
    a, b = s[0] + tau * (g[0] - s[0]), s[1] + tau * (g[1] - s[1])
    assert np.linalg.norm(a - b, axis=1).min() >= capt_min_separation(s, g) - 1e-12


def test_capt_never_collides_when_its_condition_holds():
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(400):
        n = int(rng.integers(2, 13))
        starts, slots = rng.uniform(-6, 6, (n, 2)), rng.uniform(-6, 6, (n, 2))
        r = plan_reform(starts, slots, P, mode="capt")
        goals = slots[r.assignment]
        if capt_condition(starts, goals, P.radius_m):
            checked += 1
            assert r.mode == "capt" and r.collisions == 0 and r.min_separation_m >= 2 * P.radius_m
        else:
            assert r.mode == "yield"                   # the fallback where the condition fails
    assert checked > 50


def test_capt_condition_and_mode_names():
    assert capt_condition([[0, 0], [1.0, 0]], [[5, 5], [6.0, 5]], 0.3)
    assert not capt_condition([[0, 0], [0.8, 0]], [[5, 5], [6.0, 5]], 0.3)   # 0.8 < 2*sqrt(2)*0.3
    with pytest.raises(ValueError, match="known: capt, yield, guarded"):
        plan_reform([[0, 0]], [[1, 1]], P, mode="teleport")


def test_the_monte_carlo_experiment_reports_every_mode_and_guarded_never_collides():
    """Issue 13 part 10: the experiment's turn sequences (goals behind, to the side, sharp turns)
    round a standing leader: the thesis's rule and CAPT's fallback drive through it; guarded
    never lets two robots closer than 2R, in either kind of trial."""
    out = subprocess.run([sys.executable, str(ROOT / "experiments/reform_montecarlo.py"), "--trials", "40"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    for kind in ("reshape", "turns"):
        for mode in ("yield", "capt", "guarded"):
            row = rep[kind][mode]
            assert row["trials"] == 40 and row["time_s_median"] > 0 and math.isfinite(row["min_separation_m"])
        assert rep[kind]["guarded"]["collisions"] == 0 and rep[kind]["guarded"]["min_separation_m"] >= 2 * P.radius_m
    assert rep["reshape"]["capt"]["capt_condition_held"] > 20
    assert rep["reshape"]["capt"]["collisions_where_capt_condition_held"] == 0
    assert rep["turns"]["guarded"]["stages"] > 40 and rep["turns"]["yield"]["collisions"] > 0


def test_guarded_turns_a_wedge_round_its_leader_without_coming_near_it():
    """The demo's group, goals behind it: every follower must pass the standing leader; the
    others' straight lines go through it."""
    wedge = SHAPES["wedge"].slots(4, 2.0)
    behind = -wedge[1:]                                     # the wedge turned through 180 degrees
    for mode in ("yield", "capt"):
        assert plan_reform(wedge, behind, P, mode=mode, fixed=1).min_separation_m < 2 * P.radius_m
    r = plan_reform(wedge, behind, P, mode="guarded", fixed=1)
    assert r.arrived and r.collisions == 0 and r.min_separation_m >= P.standing_m - 1e-6


def test_a_guarded_step_keeps_the_safety_distance_from_every_other_step():
    """Property: after any guarded step, every pair of moving robots is at least min(d, their
    distance before) apart over the whole step (the exact closest approach)."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        n = int(rng.integers(2, 10))
        pos = rng.uniform(-3, 3, (n, 2))
        goal = rng.uniform(-3, 3, (n, 2))
        nxt = guarded_steps(pos, goal, 0.3, P.safety_m)
        before = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        for i in range(n):
            for j in range(i + 1, n):
                r0, dv = pos[i] - pos[j], (nxt[i] - pos[i]) - (nxt[j] - pos[j])
                a = dv @ dv
                tau = np.clip(-(r0 @ dv) / a, 0, 1) if a > 1e-15 else 0.0
                assert np.linalg.norm(r0 + tau * dv) >= min(P.safety_m, before[i, j]) - 1e-6
