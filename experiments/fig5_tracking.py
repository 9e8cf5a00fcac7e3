"""The thesis's Fig. 5 experiment (S8), reproduced: ``python experiments/fig5_tracking.py [--out fig5.png]``.

Robot from (1.2, -2.0, 0), reference robot from (0, 0, pi/6) at v* = 0.3, omega* = 0,
K1 = K2 = 3, for the law exactly as printed (``s8_lyapunov``) and, beside it, Kanayama
et al.'s damped law (k_x = k_y = k_theta = 3) on the same experiment.  The model is the
kinematic unicycle of the thesis: the commanded (v, omega) act at once, so the robot's
initial velocities (v0 = 0.4, omega0 = 0.3 in the thesis) are only its state at t = 0 and
change nothing.  Writes the PNG (trajectories, errors over time, V) and prints one JSON
object: the errors at t = 1, 2, 4, 8 s and the settling time (errors within 5 cm and
0.05 rad for good) of each law.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.control.tracking import KanayamaTracking, LyapunovTracking, settling_time, simulate_tracking  # noqa: E402
from agents.geometry import Pose  # noqa: E402

ROBOT0 = Pose(1.2, -2.0, 0.0)
REFERENCE0 = Pose(0.0, 0.0, math.pi / 6)
V_REF, OMEGA_REF, T_END = 0.3, 0.0, 20.0


def run_both(t_end_s: float = T_END):
    laws = {"s8_lyapunov": LyapunovTracking(3.0, 3.0), "kanayama": KanayamaTracking(3.0, 3.0, 3.0)}
    return {name: simulate_tracking(law, ROBOT0, REFERENCE0, V_REF, OMEGA_REF, t_end_s, 0.001)
            for name, law in laws.items()}


def summary(runs) -> dict:
    out = {}
    for name, run in runs.items():
        at = {}
        for t in (1, 2, 4, 8):
            e_x, e_y, e_phi = run.errors[int(round(t / 0.001))]
            at[f"{t}s"] = {"e_x_m": round(e_x, 4), "e_y_m": round(e_y, 4), "e_phi_rad": round(e_phi, 4)}
        s = settling_time(run)
        out[name] = {"errors": at, "settling_time_s": None if s is None else round(s, 2),
                     "v_max_mps": round(max(abs(v) for v, _ in run.commands), 3),
                     "omega_max_radps": round(max(abs(w) for _, w in run.commands), 3)}
    return out


def plot(runs, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ref = runs["s8_lyapunov"].reference
    axes[0].plot([p.x for p in ref], [p.y for p in ref], "k--", label="reference")
    for name, run in runs.items():
        axes[0].plot([p.x for p in run.robot], [p.y for p in run.robot], label=name)
        axes[1].plot(run.t, [math.hypot(e[0], e[1]) for e in run.errors], label=f"{name}: |e_xy| (m)")
        axes[1].plot(run.t, [abs(e[2]) for e in run.errors], ":", label=f"{name}: |e_phi| (rad)")
        axes[2].plot(run.t, run.lyapunov, label=name)
    axes[0].set(title="trajectories (m)", aspect="equal")
    axes[1].set(title="errors over time", xlabel="t (s)")
    axes[2].set(title="Lyapunov function V", xlabel="t (s)")
    for a in axes:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="fig5_tracking.png")
    args = ap.parse_args(argv)
    runs = run_both()
    plot(runs, Path(args.out))
    print(json.dumps(summary(runs)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
