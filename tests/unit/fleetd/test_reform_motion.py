"""How the station moves followers while re-forming (S12): CAPT's moving targets, the yield rule."""
import math

import pytest

from fleetd.station.reform_motion import ReformMotion


def test_capt_targets_move_together_and_arrive_together():
    starts = {"a": (0.0, 0.0), "b": (0.0, 3.0)}
    goals = {"a": (4.0, 0.0), "b": (2.0, 3.0)}
    rm = ReformMotion("capt", starts, goals, t0_s=10.0, speed_mps=0.5, safety_m=1.0, radius_m=0.3)
    assert rm.mode == "capt" and rm.duration_s == pytest.approx(8.0)     # the longest line at 0.5 m/s
    mid = rm.targets(14.0, starts)
    assert (mid["a"].x, mid["b"].x) == pytest.approx((2.0, 1.0))          # both half way
    assert mid["a"].v_ref == pytest.approx(0.5) and mid["b"].v_ref == pytest.approx(0.25)
    assert mid["a"].yaw == pytest.approx(0.0) and not rm.finished(14.0)
    end = rm.targets(30.0, starts)
    assert (end["a"].x, end["a"].y, end["a"].v_ref, end["a"].yaw) == (4.0, 0.0, 0.0, None) and rm.finished(30.0)


def test_capt_falls_back_to_yield_when_starts_are_too_close():
    rm = ReformMotion("capt", {"a": (0.0, 0.0), "b": (0.5, 0.0)}, {"a": (5.0, 0.0), "b": (5.0, 3.0)}, 0.0, 0.5, 1.0, 0.3)
    assert rm.mode == "yield" and rm.finished(0.0)


def test_yield_holds_the_one_nearer_its_slot_until_the_other_has_passed():
    goals = {"a": (10.0, 0.0), "b": (0.0, 1.0)}
    rm = ReformMotion("yield", {"a": (0.0, 0.0), "b": (2.0, 0.5)}, goals, 0.0, 0.5, 1.0, 0.3)
    far = rm.targets(0.0, {"a": (0.0, 0.0), "b": (3.0, 0.5)})
    assert not far["a"].hold and not far["b"].hold
    near = rm.targets(1.0, {"a": (1.0, 0.0), "b": (1.5, 0.6)})             # within 1 m; b is nearer its slot
    assert near["b"].hold and (near["b"].x, near["b"].y) == (1.5, 0.6) and not near["a"].hold
    still = rm.targets(2.0, {"a": (1.4, 0.0), "b": (1.5, 0.6)})            # a is closer to its slot now, b still waits
    assert still["b"].hold and not still["a"].hold
    gone = rm.targets(3.0, {"a": (3.0, 0.0), "b": (1.5, 0.6)})
    assert not gone["b"].hold and math.isclose(gone["b"].x, 0.0)


def _wall_clearance(x_wall: float):
    """Distance to a wall filling x >= x_wall (analytic)."""
    import numpy as np
    return lambda p: np.maximum(0.0, x_wall - np.asarray(p, float).reshape(-1, 2)[:, 0])


def test_yield_holds_a_follower_whose_next_step_nears_an_obstacle_within_the_distance():
    goals = {"a": (9.7, 0.0), "b": (0.0, 5.0)}             # a's slot is too near the wall to reach
    rm = ReformMotion("yield", {"a": (0.0, 0.0), "b": (0.0, 0.0)}, goals, 0.0, 0.5, 1.0, 0.3,
                      clearance=_wall_clearance(10.0), obstacle_m=0.6)
    assert not rm.targets(0.0, {"a": (5.0, 0.0), "b": (0.0, 2.0)})["a"].hold        # 5 m from the wall
    assert not rm.targets(1.0, {"a": (9.25, 0.0), "b": (0.0, 2.0)})["a"].hold    # next step still 0.65 m off
    held = rm.targets(2.0, {"a": (9.35, 0.0), "b": (0.0, 2.0)})["a"]             # its next step is 0.55 m off
    assert held.hold and (held.x, held.y) == (9.35, 0.0)
    # moving away from (or along) the wall is never held: a follower that starts near one can leave
    rm = ReformMotion("yield", {"a": (9.8, 0.0)}, {"a": (5.0, 0.0)}, 0.0, 0.5, 1.0, 0.3,
                      clearance=_wall_clearance(10.0), obstacle_m=0.6)
    assert not rm.targets(0.0, {"a": (9.8, 0.0)})["a"].hold


def test_capt_runs_as_yield_when_a_line_passes_near_an_obstacle():
    starts, goals = {"a": (0.0, 0.0), "b": (0.0, 3.0)}, {"a": (4.0, 0.0), "b": (2.0, 3.0)}
    clear = ReformMotion("capt", starts, goals, 0.0, 0.5, 1.0, 0.3, clearance=_wall_clearance(10.0), obstacle_m=0.6)
    near = ReformMotion("capt", starts, goals, 0.0, 0.5, 1.0, 0.3, clearance=_wall_clearance(4.3), obstacle_m=0.6)
    assert clear.mode == "capt" and near.mode == "yield"


def test_clearance_lookup_is_the_distance_to_the_nearest_blocked_cell():
    import numpy as np

    from fleetd.mapping.occupancy import clearance_lookup

    res = 0.1
    blocked = np.zeros((100, 200), np.uint8)      # 20 m x 10 m from (0, 0)
    blocked[:, 150:] = 1                          # a wall from x = 15 m
    blocked[40:60, 20:40] = 1                     # a box x 2..4, y 4..6
    look = clearance_lookup(blocked, res, 0.0, 0.0)
    d = look(np.array([[10.05, 5.05], [14.55, 1.05], [3.05, 8.05], [-1.0, 0.0]]))
    assert d[0] == pytest.approx(min(15.0 - 10.05, 10.05 - 4.0), abs=res)
    assert d[1] == pytest.approx(0.45, abs=res)
    assert d[2] == pytest.approx(2.05, abs=res)
    assert d[3] == 0.0                            # off the grid


def test_guarded_sends_followers_round_the_leader_not_through_it():
    """Turned around (goals behind), a follower's line to its slot runs through the leader at the
    anchor; guarded's next point keeps the full safety distance from where the leader reports
    itself, and a follower at its slot is sent the slot itself."""
    from fleetd.station.reform_motion import LEADER

    starts = {"a": (-2.0, 0.1), "b": (2.0, 2.0)}
    goals = {"a": (2.0, 0.0), "b": (2.05, 2.0)}
    rm = ReformMotion("guarded", starts, goals, 0.0, 0.5, 1.0, 0.25, anchor=(0.0, 0.0))
    here = dict(starts)
    for _ in range(200):
        t = rm.targets(0.0, {**here, LEADER: (0.0, 0.0)})
        assert t["b"].x == 2.05 and not t["b"].hold                       # at its slot: the slot
        if t["a"].hold:
            break
        assert math.hypot(t["a"].x, t["a"].y) >= 1.0 - 1e-9               # never nearer the leader than d
        here["a"] = (t["a"].x, t["a"].y)                                   # the follower gets there
        if math.dist(here["a"], goals["a"]) < 0.25:
            break
    assert math.dist(here["a"], goals["a"]) < 0.25, here["a"]


def test_a_re_form_has_arrived_only_when_every_follower_is_at_its_final_slot():
    """A follower told to hold, or sent the next point of a guarded step, is at the point it is sent
    (its agent says ``at_slot``) long before it is at its slot: that had ended re-forms early."""
    goals = {"a": (4.0, 0.0), "b": (0.0, 3.0)}
    for mode in ("guarded", "yield", "direct"):
        rm = ReformMotion(mode, {"a": (0.0, 0.0), "b": (0.0, 1.0)}, goals, 0.0, 0.5, 1.0, 0.3)
        assert rm.finished(0.0)                                     # no synchronised lines to wait for
        assert not rm.arrived({"a": (0.0, 0.0), "b": (0.0, 1.0)})
        assert not rm.arrived({"a": (4.0, 0.0), "b": (0.0, 2.5)})   # b 0.5 m short
        assert rm.arrived({"a": (3.9, 0.1), "b": (0.1, 3.0)})       # within arrived_m (0.25 m)
