"""Choosing the formation from the free width ahead, with hysteresis."""
import numpy as np
import pytest

from fleetd.formation.choice import FormationChooser, free_width_along


def _corridor(gap_m: float, res: float = 0.1):
    """60 m x 40 m, a wall across x = 20..22 with a gap of ``gap_m`` centred on y = 0."""
    h, w = int(40 / res), int(60 / res)
    blocked = np.zeros((h, w), np.uint8)
    ys = -20 + (np.arange(h) + 0.5) * res
    xs = -10 + (np.arange(w) + 0.5) * res
    wall_cols = (xs >= 20) & (xs <= 22)
    wall_rows = np.abs(ys) > gap_m / 2
    blocked[np.ix_(wall_rows, wall_cols)] = 1
    return blocked, res, -10.0, -20.0


def test_free_width_is_the_gap_ahead_and_open_ground_elsewhere():
    blocked, res, x0, y0 = _corridor(3.0)
    route = [(0.0, 0.0), (40.0, 0.0)]
    assert free_width_along(blocked, res, x0, y0, route, ahead_m=10.0) == pytest.approx(30.0)   # open: 2 x max_m
    w = free_width_along(blocked, res, x0, y0, route, ahead_m=25.0)
    assert w == pytest.approx(3.0, abs=2 * res)
    # past the wall the room is back
    assert free_width_along(blocked, res, x0, y0, [(25.0, 0.0), (40.0, 0.0)], ahead_m=10.0) == pytest.approx(30.0)


def test_narrows_at_once_and_widens_only_with_room_to_spare():
    ch = FormationChooser(("wedge", "column"), robot_radius_m=0.3, margin_m=0.3, hysteresis_m=1.0)
    need = ch.needed_m("wedge", 4, 2.0)               # wedge of 4 (arms of 2 and 1): 3 x 1.41 m wide, + 1.2 m
    assert need == pytest.approx(3 * 2 ** 0.5 + 1.2)
    widths = [30, 30, need - 0.1, need - 0.1, need + 0.5, need + 0.9, need + 1.1, 30]
    picks = [ch.choose(w, 4, 2.0) for w in widths]
    assert picks == ["wedge", "wedge", "column", "column", "column", "column", "wedge", "wedge"]


def test_nothing_fits_gives_the_narrowest_and_unknown_shapes_are_refused():
    ch = FormationChooser(("wedge", "line", "column"))
    assert ch.choose(0.5, 4, 2.0) == "column"
    with pytest.raises(ValueError, match="unknown formation"):
        FormationChooser(("wedge", "blob"))
