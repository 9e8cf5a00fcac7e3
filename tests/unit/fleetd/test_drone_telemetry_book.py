"""The drone link's state logic, message by message (pure: pymavlink messages built here, no sockets)."""
import math

import pytest

from agents.geometry.geodesy import LocalFrame
from fleetd.drone import Flight, LinkState, StreamStatus
from fleetd.drone.mavlink_io import mav
from fleetd.drone.streams import StreamWatch
from fleetd.drone.telemetry_book import EKF_POSITION, TelemetryBook, arming_readiness

FRAME = LocalFrame(47.397742, 8.545594, 488.0)
EKF_OK = EKF_POSITION | mav.ESTIMATOR_ATTITUDE | mav.ESTIMATOR_VELOCITY_HORIZ


def position(x=3.0, y=4.0, rel_alt=0.0, vz=0.0, boot_ms=1000, zero=False):
    if zero:
        return mav.MAVLink_global_position_int_message(boot_ms, 0, 0, 0, 0, 0, 0, 0, 0)
    lat, lon, alt = FRAME.to_geodetic(x, y, rel_alt)
    return mav.MAVLink_global_position_int_message(boot_ms, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                   int(round(alt * 1000)), int(rel_alt * 1000), 0, 0,
                                                   int(-vz * 100), 9000)


def heartbeat(armed: bool):
    base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base, 4, 4, 3)


def gps(fix):
    return mav.MAVLink_gps_raw_int_message(0, fix, 0, 0, 0, 80, 120, 0, 65535, 12)


def ext(state):
    return mav.MAVLink_extended_sys_state_message(0, state)


def sys_status(prearm: bool):
    bit = mav.MAV_SYS_STATUS_PREARM_CHECK
    return mav.MAVLink_sys_status_message(bit, bit, bit if prearm else 0, 0, 16000, 0, 90, 0, 0, 0, 0, 0, 0)


def snap(book, now):
    return book.snapshot(now, LinkState.CONNECTED, 0)


def test_a_position_in_the_local_frame_with_its_age():
    book = TelemetryBook(FRAME, stale_after_s=3.0)
    book.update(position(3.0, 4.0, rel_alt=12.0), 10.0)
    t = snap(book, 10.5)
    assert (t.x_m, t.y_m) == pytest.approx((3.0, 4.0), abs=0.02) and t.rel_alt_m == pytest.approx(12.0)
    assert t.alt_m == pytest.approx(12.0, abs=0.01) and t.ages_s["position"] == pytest.approx(0.5)
    assert t.yaw_rad == pytest.approx(0.0, abs=1e-6)          # heading 90 deg (east) is ENU yaw 0


def test_zero_position_no_fix_and_a_bad_ekf_are_never_positions():
    book = TelemetryBook(FRAME)
    book.update(position(zero=True), 1.0)
    t = snap(book, 1.0)
    assert not t.has_position and math.isnan(t.alt_m) and "no EKF origin" in t.unavailable["position"]
    book.update(position(), 2.0)
    book.update(gps(mav.GPS_FIX_TYPE_2D_FIX), 2.0)
    assert "no 3D GPS fix" in snap(book, 2.0).unavailable["position"]
    book.update(gps(mav.GPS_FIX_TYPE_3D_FIX), 2.1)
    book.update(mav.MAVLink_ekf_status_report_message(EKF_OK | mav.ESTIMATOR_CONST_POS_MODE, 0, 0, 0, 0, 0, 0), 2.1)
    assert "EKF has no absolute" in snap(book, 2.1).unavailable["position"]
    book.update(mav.MAVLink_ekf_status_report_message(EKF_OK, 0, 0, 0, 0, 0, 0), 2.2)
    assert snap(book, 2.2).has_position


def test_stale_values_turn_null_with_the_reason():
    book = TelemetryBook(FRAME, stale_after_s=3.0)
    book.update(position(), 0.0)
    book.update(sys_status(True), 0.0)
    t = snap(book, 3.5)
    assert not t.has_position and "stale" in t.unavailable["position"] and "3.5 s ago" in t.unavailable["position"]
    assert math.isnan(t.battery_v) and t.battery_pct == -1 and "stale" in t.unavailable["battery"]
    assert t.ages_s["position"] == pytest.approx(3.5)


def test_landed_from_extended_sys_state_else_inferred():
    book = TelemetryBook(FRAME)
    book.update(heartbeat(armed=True), 0.0)
    book.update(position(rel_alt=30.0), 0.0)
    book.update(ext(mav.MAV_LANDED_STATE_IN_AIR), 0.0)
    t = snap(book, 0.1)
    assert t.landed is False and t.flight is Flight.IN_AIR and t.landed_source == "extended_sys_state"
    # EXTENDED_SYS_STATE goes stale: armed at 30 m is in the air, inferred (ArduCopter said landed: the API must not)
    book.update(position(rel_alt=30.0), 5.0)
    t = snap(book, 5.0)
    assert t.landed is False and t.flight is Flight.IN_AIR and t.landed_source == "inferred"
    book.update(position(rel_alt=0.2), 6.0)
    assert snap(book, 6.0).landed is True
    book.update(position(rel_alt=1.5, vz=1.2), 7.0)
    assert snap(book, 7.0).flight is Flight.TAKING_OFF
    book.update(heartbeat(armed=False), 8.0)
    book.update(position(rel_alt=0.0), 8.0)
    assert snap(book, 8.0).landed is True


def test_no_landed_state_without_a_source():
    book = TelemetryBook(FRAME)
    book.update(heartbeat(armed=True), 0.0)
    t = snap(book, 0.0)
    assert t.landed is None and t.flight is Flight.UNKNOWN and "no EXTENDED_SYS_STATE" in t.unavailable["landed"]


def test_a_reboot_shows_as_time_since_boot_going_back_and_forgets_the_old_values():
    book = TelemetryBook(FRAME)
    book.update(position(boot_ms=500_000), 0.0)
    book.update(sys_status(True), 0.0)
    assert not book.update(position(boot_ms=501_000), 1.0)
    assert book.update(mav.MAVLink_attitude_message(2_000, 0, 0, 0, 0, 0, 0), 2.0)   # rebooted
    t = snap(book, 2.0)
    assert not t.has_position and "battery" in t.unavailable    # nothing from before the reboot


def test_home_is_not_stale_and_readiness_needs_position_and_prearm():
    book = TelemetryBook(FRAME, stale_after_s=1.0)
    assert arming_readiness(snap(book, 0.0)) == "no GLOBAL_POSITION_INT (not received)"
    lat, lon, alt = FRAME.to_geodetic(1.0, 2.0, 0.0)
    book.update(mav.MAVLink_home_position_message(int(lat * 1e7), int(lon * 1e7), int(alt * 1000), 0, 0, 0,
                                                  [1, 0, 0, 0], 0, 0, 0), 0.0)
    book.update(position(), 10.0)
    book.update(sys_status(False), 10.0)
    t = snap(book, 10.0)
    assert t.home == pytest.approx((1.0, 2.0, 0.0), abs=0.02)
    assert arming_readiness(t) == "the vehicle's pre-arm checks fail"
    book.update(sys_status(True), 10.1)
    assert arming_readiness(snap(book, 10.1)) is None
    # Silence is not readiness: an asked-for EKF report that has not come yet holds it back.
    pending = [StreamStatus("EKF_STATUS_REPORT", 1.0, "requested"), StreamStatus("ATTITUDE", 10.0, "requested")]
    assert arming_readiness(snap(book, 10.1), pending) == "waiting for EKF_STATUS_REPORT (asked for, not arrived yet)"
    assert arming_readiness(snap(book, 10.1), [StreamStatus("EKF_STATUS_REPORT", 1.0, "unsupported")]) is None
    assert arming_readiness(book.snapshot(10.1, LinkState.LOST, 0)) == "the drone link is lost"
    assert arming_readiness(None).startswith("waiting")


def test_stream_watch_asks_once_more_then_reports_missing():
    w = StreamWatch({"GLOBAL_POSITION_INT": 10.0, "EXTENDED_SYS_STATE": 2.0, "EKF_STATUS_REPORT": 1.0}, grace_s=3.0)
    for name in w.wanted:
        w.asked(name, "accepted", 0.0)
    w.asked("EKF_STATUS_REPORT", "unsupported", 0.0)
    for k in range(40):
        w.seen("GLOBAL_POSITION_INT", 0.1 * k)
    assert w.check(2.0) == ([], [])
    assert w.check(3.5) == (["EXTENDED_SYS_STATE"], [])        # not seen in 3 s: asked once more
    w.asked("EXTENDED_SYS_STATE", "accepted", 3.5)
    again, missing = w.check(7.0)
    assert missing == ["EXTENDED_SYS_STATE"] and again == ["GLOBAL_POSITION_INT"]   # that one stopped too
    status = {s.name: s for s in w.status(7.0)}
    assert status["EXTENDED_SYS_STATE"].state == "missing" and status["EKF_STATUS_REPORT"].state == "unsupported"
    assert status["GLOBAL_POSITION_INT"].measured_hz == pytest.approx(10.0, rel=0.01)
    w.seen("EXTENDED_SYS_STATE", 8.0)                          # it comes after all
    assert {s.name: s.state for s in w.status(8.0)}["EXTENDED_SYS_STATE"] == "ok"
    w.restart()
    assert {s.state for s in w.status(9.0)} == {"not_asked"}
