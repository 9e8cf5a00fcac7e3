"""Pure parts of the hardware drivers and device emulators: wheel odometry, the NMEA checksum
(against real receivers' sentences), gpsd's error estimates, the Rover autopilot's rules."""
import math

import pytest

from agents.config.drivers import GpsdConfig
from agents.drivers.diff_drive import EncoderOdometry, WheelGeometry, counter_delta
from agents.drivers.gpsd import fix_std_m
from sim_backends.devices.gnss import checksum, nmea_fix
from sim_backends.world.rover_autopilot import GUIDED_TIMEOUT_S, RoverAutopilot, RoverDenied, RoverMode, RoverParams


def test_a_32_bit_counter_that_wraps_counts_on():
    assert counter_delta(5, (1 << 32) - 5) == 10
    assert counter_delta((1 << 32) - 5, 5) == -10
    assert counter_delta(1000, 400) == 600


def test_odometry_of_a_square_driven_back_to_its_start():
    g = WheelGeometry(counts_per_rev=1000.0, wheel_diameter_m=0.1, track_m=0.5)
    odo = EncoderOdometry(g)
    left = right = 0.0
    t = 0.0
    odo.update(0, 0, t)
    for _side in range(4):
        for _ in range(100):                   # 1 m straight
            left += 0.01 * g.counts_per_m
            right += 0.01 * g.counts_per_m
            t += 0.02
            odo.update(round(left), round(right), t)
        for _ in range(100):                   # a quarter turn on the spot, counter-clockwise
            d = 0.5 * g.track_m * (math.pi / 2) / 100 * g.counts_per_m
            left -= d
            right += d
            t += 0.02
            odo.update(round(left), round(right), t)
    assert math.hypot(odo.x_m, odo.y_m) < 0.02 and abs(math.remainder(odo.yaw_rad, 2 * math.pi)) < 0.02
    assert g.body_velocity(*g.wheel_speeds(0.4, 0.8)) == pytest.approx((0.4, 0.8))


def test_nmea_checksums_match_a_real_receivers_sentences(shared_data):
    lines = [ln for ln in (shared_data / "gps" / "haicom-305N.log").read_text().splitlines() if ln.startswith("$")]
    assert lines
    for line in lines[:50]:
        body, cs = line[1:].split("*")
        assert checksum(body) == cs.strip().upper()


def test_the_simulators_sentences_check():
    for sentence in nmea_fix(12.5, -27.21, 153.05, 4.0, 0.8, 0.5, 0.3).strip().split("\r\n"):
        body, cs = sentence[1:].split("*")
        assert checksum(body) == cs
    assert "S" in nmea_fix(0.0, -27.21, 153.05, 4.0, 0.8, 0.0, 0.0) and ",E," in nmea_fix(0.0, -27.21, 153.05, 4, 1, 0, 0)


def test_gpsd_error_estimates_become_the_fusions_sigma():
    cfg = GpsdConfig()
    assert fix_std_m({"mode": 3, "epx": 4.0, "epy": 4.0}, cfg) == pytest.approx(2.0)        # 95 % -> 1 sigma
    assert fix_std_m({"mode": 3, "eph": 6.0}, cfg) == pytest.approx(3.0)
    assert fix_std_m({"mode": 3}, cfg) == cfg.fallback_std_m
    assert fix_std_m({"mode": 3, "eph": 6.0}, cfg, {"lat": 0.3, "lon": 0.4}) == pytest.approx(math.sqrt(0.125))
    assert fix_std_m({"mode": 2, "eph": 6.0}, cfg) == pytest.approx(6.0)                    # 2D: variance x4
    assert fix_std_m({"mode": 3, "epx": 0.001, "epy": 0.001}, cfg) == cfg.min_std_m


def test_the_rover_refuses_before_its_ekf_and_stops_by_itself():
    ap = RoverAutopilot(gps_fix_s=1.0, origin_s=2.0)
    ap.step(0.5)
    with pytest.raises(RoverDenied, match="GUIDED requires position"):
        ap.set_mode(RoverMode.GUIDED)
    with pytest.raises(RoverDenied, match="PreArm: GPS 1: Bad fix"):
        ap.arm()
    ap.step(1.5)
    with pytest.raises(RoverDenied, match="waiting for home"):
        ap.arm()
    ap.step(2.5)
    ap.set_mode(RoverMode.GUIDED)
    assert ap.velocity_target(0.5, 0.1)
    assert ap.step(2.6) == (0.0, 0.0, True), "disarmed: nothing moves"
    ap.arm()
    ap.velocity_target(0.5, 0.1)
    assert ap.step(2.7) == (0.5, 0.1, False)
    assert ap.step(2.7 + GUIDED_TIMEOUT_S + 0.1) == (0.0, 0.0, True), "an old target is not driven"
    ap.set_mode(RoverMode.HOLD)
    assert not ap.velocity_target(0.5, 0.0), "targets only in GUIDED"


def test_the_rovers_gcs_failsafe_holds_only_when_enabled():
    for enabled, mode in ((1, RoverMode.HOLD), (0, RoverMode.GUIDED)):
        ap = RoverAutopilot(0.0, 0.0, RoverParams(FS_GCS_ENABLE=enabled))
        ap.step(0.1)
        ap.set_mode(RoverMode.GUIDED)
        ap.arm()
        ap.gcs_heartbeat()
        ap.step(0.1 + ap.params.FS_GCS_TIMEOUT + 0.5)
        assert ap.mode is mode
    assert any("Failsafe: GCS" in t for _, t in RoverAutopilot(0.0, 0.0).take_events().texts) is False
