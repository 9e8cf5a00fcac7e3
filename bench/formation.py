"""Group control (S10, S13): the auction against scipy's ``linear_sum_assignment`` for n = 10,
50, 200 (squared distances between random positions and slots; the two interleaved, medians,
every answer checked against scipy's optimum),
and the station's step (coordinator + formation slots + assignment) per tick for 4, 12 and 50
robots keeping formation, against the step for 4; and with slots along the leader's trail,
against the rigid leader frame."""
from __future__ import annotations

import time

import numpy as np

from agents.wire.messages import Pose2D, RobotAutomatonState, RobotRole, RobotState
from bench.precondition import PreconditionFailed
from fleetd.config import StationConfig
from fleetd.formation.auction import auction
from fleetd.formation.wedge import wedge_offsets
from fleetd.station import Station


def _auction_rows(passes: int = 3) -> list[dict]:
    """The auction and scipy on the same matrix, one after the other, matrix by matrix; the
    median and p95 of each; every auction's total checked against scipy's optimum (a total above
    it by more than the auction's tolerance fails the row)."""
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(3)
    auction(np.zeros((2, 2)))   # compile outside the timings
    rows = []
    for n in (10, 50, 200):
        count = 20 if n < 200 else 5
        costs = [((p[:, None] - s[None]) ** 2).sum(axis=2)
                 for p, s in ((rng.uniform(-50, 50, (n, 2)), rng.uniform(-50, 50, (n, 2))) for _ in range(count))]
        ours, ref, worst = [], [], 0.0
        for _ in range(passes):
            for cost in costs:
                t0 = time.perf_counter()
                slots, _bids = auction(cost)
                ours.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                r, c = linear_sum_assignment(cost)
                ref.append(time.perf_counter() - t0)
                best = float(cost[r, c].sum())
                worst = max(worst, (float(cost[np.arange(n), slots].sum()) - best) / best)
        med, p95 = 1000.0 * float(np.median(ours)), 1000.0 * float(np.percentile(ours, 95))
        rmed = 1000.0 * float(np.median(ref))
        row = {"key": f"auction_{n}", "figure": f"auction, {n} robots to {n} slots (squared distances), median (p95 {p95:.3f} ms); "
                         f"{count} matrices x {passes} passes, interleaved; total at most {worst:.1e} above the optimum",
               "value": round(med, 3), "unit": "ms", "target": "", "reference": "scipy linear_sum_assignment, median",
               "reference_value": round(rmed, 3), "ratio": round(med / rmed, 2)}
        if worst > 1e-6:
            row["failed"] = f"an assignment's total {worst:.2e} above scipy's optimum"
        rows.append(row)
    return rows


def _station_with(n: int, frame: str = "leader") -> tuple[Station, float]:
    cfg = StationConfig.model_validate({"map": {"bounds_m": [-200, -200, 400, 200]},
                                        "mission": {"formation": "wedge", "formation_frame": frame}})
    st = Station(cfg)
    # every robot on its wedge slot: at 1.4 m a rank (the slots are 1.414 m) the 50th robot stood
    # 34 cm off its slot, and the group never left its re-form
    offs = [(0.0, 0.0)] + wedge_offsets(n - 1, cfg.mission.spacing_m)

    def report(t: float, automaton: RobotAutomatonState, at_slot: bool) -> None:
        for k, (x, y) in enumerate(offs):
            rid = f"r{k + 1:02d}"
            st.on_robot_state(RobotState(
                stamp_s=t, robot_id=rid, role=RobotRole.LEADER if k == 0 else RobotRole.FOLLOWER,
                pose=Pose2D(x_m=x, y_m=y, yaw_rad=0.0), v_mps=0.0, omega_radps=0.0, var_x_m2=0.01, var_y_m2=0.01,
                var_yaw_rad2=0.001, automaton=automaton, at_slot=at_slot), t)

    for k in range(n):
        st.on_presence(f"r{k + 1:02d}", True, 0.0)
    report(0.0, RobotAutomatonState.STATIONARY, False)
    st.set_goals([(150.0, 0.0)])
    st.start(0.0)
    st.step(0.05)
    report(0.1, RobotAutomatonState.REFORMING, True)
    st.step(0.1)
    report(0.15, RobotAutomatonState.FORMATION, True)
    return st, 0.2


def _leader_at(st: Station, t: float, x: float) -> None:
    st.on_robot_state(RobotState(
        stamp_s=t, robot_id="r01", role=RobotRole.LEADER, pose=Pose2D(x_m=x, y_m=0.0, yaw_rad=0.0), v_mps=0.6,
        omega_radps=0.0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.001,
        automaton=RobotAutomatonState.FORMATION, at_slot=True), t)


def _per_tick_ms(n: int, frame: str) -> float:
    """The station's step with the leader driving on at 0.6 m/s (its report is part of the tick)."""
    st, t0 = _station_with(n, frame)
    ticks = [t0 + 0.05 * k for k in range(400)]
    t = time.perf_counter()
    for k, now in enumerate(ticks):
        _leader_at(st, now, 0.03 * k)
        st.step(now)
    ms = 1000.0 * (time.perf_counter() - t) / len(ticks)
    if st.coordinator.state.value != "keep_formation":
        raise PreconditionFailed(f"{n} robots: the station is in {st.coordinator.state.value}, not keeping formation")
    return ms


def _station_rows() -> list[dict]:
    per_tick = {n: _per_tick_ms(n, "leader") for n in (4, 12, 50)}
    trail = {n: _per_tick_ms(n, "trail") for n in (12, 50)}
    rows = [{"key": f"step_{n}", "figure": f"station step (coordinator + formation slots) per tick, {n} robots keeping formation",
             "value": round(per_tick[n], 4), "unit": "ms", "target": "", "reference": "the same with 4 robots",
             "reference_value": round(per_tick[4], 4), "ratio": round(per_tick[n] / per_tick[4], 2)}
            for n in (4, 12, 50)]
    rows += [{"key": f"trail_{n}", "figure": f"the same, {n} robots, slots along the leader's trail (formation_frame = trail)",
              "value": round(trail[n], 4), "unit": "ms", "target": "", "reference": f"rigid leader frame, {n} robots",
              "reference_value": round(per_tick[n], 4), "ratio": round(trail[n] / per_tick[n], 2)}
             for n in (12, 50)]
    return rows


def run() -> list[dict]:
    return _auction_rows() + _station_rows()
