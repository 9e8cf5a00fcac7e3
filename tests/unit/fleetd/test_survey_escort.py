import math

import pytest

from fleetd.perception.camera_model import CameraModel
from fleetd.drone_guidance.escort import EscortParams, escort_target, hold_altitude
from fleetd.drone_guidance.survey import lawnmower

CAM = CameraModel(width_px=1000, height_px=750, fx_px=1000.0, fy_px=1000.0)


def test_footprint_and_fov():
    w, h = CAM.footprint_m(20.0)
    assert (w, h) == pytest.approx((20.0, 15.0))
    assert CAM.hfov_rad == pytest.approx(2 * math.atan(0.5))
    assert CAM.altitude_to_cover(10.0, 5.0) == pytest.approx(20.0)


def test_lawnmower_spacing_covers_the_area_with_the_overlap():
    area = [(0, 0), (100, 0), (100, 40), (0, 40)]
    s = lawnmower(area, 20.0, CAM, side_overlap=0.5, front_overlap=0.6)
    assert s.heading_rad == pytest.approx(0.0)
    assert s.line_spacing_m == pytest.approx(10.0) and s.trigger_spacing_m == pytest.approx(6.0)
    ys = sorted({round(y, 6) for _, y, _ in s.waypoints})
    assert ys[0] == pytest.approx(5.0) and ys[-1] == pytest.approx(35.0)
    assert all(b - a <= 10.0 + 1e-9 for a, b in zip(ys, ys[1:]))
    # Strips of half-width 10 m around each line cover [0, 40] across.
    assert ys[0] - 10 <= 0 and ys[-1] + 10 >= 40
    # Lines alternate direction and span the area.
    xs = [x for x, _, _ in s.waypoints]
    assert xs[:4] == pytest.approx([0, 100, 100, 0])
    assert all(z == 20.0 for _, _, z in s.waypoints)


def test_lawnmower_on_a_rotated_triangle_stays_inside_its_hull():
    area = [(0, 0), (60, 30), (10, 50)]
    s = lawnmower(area, 15.0, CAM)
    assert len(s.waypoints) >= 4 and len(s.waypoints) % 2 == 0
    for x, y, _ in s.waypoints:
        assert -1e-6 <= x <= 60 + 1e-6 and -1e-6 <= y <= 50 + 1e-6


@pytest.mark.parametrize("bad", [dict(area=[(0, 0), (1, 1)]), dict(side_overlap=1.0), dict(alt=0.0)])
def test_lawnmower_bad_input(bad):
    area = bad.get("area", [(0, 0), (10, 0), (10, 10)])
    with pytest.raises(ValueError):
        lawnmower(area, bad.get("alt", 10.0), CAM, side_overlap=bad.get("side_overlap", 0.5))


def test_escort_keeps_the_group_and_the_route_ahead_in_view():
    robots = [(0.0, 0.0), (-1.4, 1.4), (-1.4, -1.4), (-2.8, 2.8)]
    p = EscortParams(lead_m=4.0, lookahead_m=12.0, margin_m=2.0, min_alt_m=5.0, max_alt_m=100.0)
    t = escort_target(robots, 0.0, CAM, p)
    assert t.x_m > 0 and t.yaw_rad == 0.0
    w, h = CAM.footprint_m(t.alt_m)
    # Heading east: the image's y axis (h) runs east-west, its x axis (w) north-south.
    for x, y in robots + [(robots[0][0] + 16.0, 0.0)]:
        assert abs(x - t.x_m) <= h / 2 + 1e-9 and abs(y - t.y_m) <= w / 2 + 1e-9


def test_escort_altitude_is_clamped():
    assert escort_target([(0.0, 0.0)], 1.0, CAM, EscortParams(max_alt_m=25.0)).alt_m == 25.0
    tiny = EscortParams(lead_m=0.0, lookahead_m=0.5, margin_m=0.5, min_alt_m=12.0)
    assert escort_target([(0.0, 0.0)], 1.0, CAM, tiny).alt_m == 12.0
    with pytest.raises(ValueError):
        escort_target([], 0.0, CAM)


def test_escort_altitude_is_held_constant_within_a_band():
    assert hold_altitude(None, 20.0) == 20.0
    assert hold_altitude(20.0, 18.0) == 20.0     # could come down a little: stays
    assert hold_altitude(20.0, 23.0) == 23.0     # the view needs more: climbs
    assert hold_altitude(23.0, 17.5) == 17.5     # 5.5 m lower is enough: comes down


def test_a_survey_of_too_many_lines_is_refused_before_it_is_built():
    huge = [(0.0, 0.0), (1e7, 0.0), (1e7, 1e7), (0.0, 1e7)]
    with pytest.raises(ValueError, match="more than the 200 a survey may have"):
        lawnmower(huge, 20.0, CAM)
    with pytest.raises(ValueError, match="more than the 3"):
        lawnmower([(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)], 20.0, CAM, max_lines=3)
    assert len(lawnmower([(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)], 20.0, CAM).waypoints) <= 400
