"""How the station moves followers while re-forming (S12): CAPT's moving targets, the yield rule."""
import math

import pytest

from fleetd.reform_motion import ReformMotion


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
