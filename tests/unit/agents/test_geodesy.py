import math

import numpy as np
import pytest

from agents.geometry.geodesy import (
    LocalFrame,
    ecef_to_geodetic,
    enu_yaw_to_heading,
    geodetic_to_ecef,
    heading_to_enu_yaw,
)


def test_ecef_of_known_points():
    assert geodetic_to_ecef(0.0, 0.0, 0.0) == pytest.approx((6378137.0, 0.0, 0.0))
    x, y, z = geodetic_to_ecef(90.0 - 1e-12, 0.0, 0.0)
    assert z == pytest.approx(6356752.314245, abs=1e-3)   # the WGS84 semi-minor axis


@pytest.mark.parametrize("lat,lon,alt", [(55.75, 37.62, 150.0), (-33.9, 151.2, 5.0), (0.0, -179.9, 8000.0),
                                         (78.2, 15.6, -20.0)])
def test_geodetic_round_trip(lat, lon, alt):
    back = ecef_to_geodetic(*geodetic_to_ecef(lat, lon, alt))
    assert back[0] == pytest.approx(lat, abs=1e-10) and back[1] == pytest.approx(lon, abs=1e-10)
    assert back[2] == pytest.approx(alt, abs=1e-6)


def test_local_frame_axes_and_scale_at_the_equator():
    f = LocalFrame(0.0, 0.0, 0.0)
    e, n, u = f.to_local(0.0, 0.001, 0.0)
    assert e == pytest.approx(111.3195, abs=1e-3) and abs(n) < 1e-6   # 1 mdeg of longitude on the equator
    e, n, u = f.to_local(0.001, 0.0, 0.0)
    assert n == pytest.approx(110.5743, abs=1e-3) and abs(e) < 1e-6    # 1 mdeg of latitude (meridian arc)
    assert f.to_local(0.0, 0.0, 10.0) == pytest.approx((0.0, 0.0, 10.0), abs=1e-9)


def test_local_round_trip_over_a_site():
    f = LocalFrame(50.8197, -0.1366, 30.0)   # Brighton
    rng = np.random.default_rng(0)
    for e, n, u in rng.uniform(-5000, 5000, size=(50, 3)):
        lat, lon, alt = f.to_geodetic(e, n, u)
        assert f.to_local(lat, lon, alt) == pytest.approx((e, n, u), abs=1e-6)


def test_headings():
    assert enu_yaw_to_heading(0.0) == pytest.approx(math.pi / 2)   # facing east
    assert enu_yaw_to_heading(math.pi / 2) == pytest.approx(0.0)   # facing north
    for yaw in np.linspace(-3.1, 3.1, 13):
        assert heading_to_enu_yaw(enu_yaw_to_heading(yaw)) == pytest.approx(yaw)


def test_bad_origin_is_refused():
    with pytest.raises(ValueError):
        LocalFrame(91.0, 0.0)
