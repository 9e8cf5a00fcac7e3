"""The simulated drone speaks MAVLink 2 like an ArduCopter vehicle (pymavlink as the GCS, real UDP),
as strictly as ArduCopter 4.7 SITL did with fleetd (issue 15): nothing but heartbeats unless asked,
no position before the EKF origin, take-offs cancelled by early targets, AUTO waiting for
MISSION_START on the ground, home moved at arming, the mission's RTL flown inside AUTO."""
import math
import socket
import time

import pytest

from fleetd.drone.mavlink_io import mav
from sim_backends.config.scenario import DroneSpec
from sim_backends.world.autopilot import Mode
from tests.conftest import wait_for

GUIDED, LOITER, RTL = int(Mode.GUIDED), int(Mode.LOITER), int(Mode.RTL)
CUSTOM = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


def takeoff(gcs, alt=10.0):
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt) == mav.MAV_RESULT_ACCEPTED
    gcs.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT" and m.relative_alt > (alt - 0.5) * 1000, 30,
             f"climb to {alt} m")


def kinds_during(gcs, seconds: float) -> set[str]:
    seen = set()
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        gcs.heartbeat()
        msg = gcs.conn.recv_match(blocking=True, timeout=0.05)
        if msg is not None:
            seen.add(msg.get_type())
    return seen


def test_heartbeat_is_an_arducopter_quad_and_nothing_else_unless_asked(drone_and_gcs):
    _drone, gcs = drone_and_gcs
    hb = gcs.recv("HEARTBEAT")
    assert hb.type == mav.MAV_TYPE_QUADROTOR and hb.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.custom_mode == int(Mode.STABILIZE) and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert gcs.conn.WIRE_PROTOCOL_VERSION == "2.0"
    # 12 simulated seconds: heartbeats, texts, and HOME_POSITION once, when the EKF origin sets home.
    assert kinds_during(gcs, 1.5) <= {"HEARTBEAT", "STATUSTEXT", "HOME_POSITION"}
    # ArduPilot's stream groups by REQUEST_DATA_STREAM: EXTENDED_SYS_STATE is in none of them.
    gcs.conn.mav.request_data_stream_send(1, 1, mav.MAV_DATA_STREAM_ALL, 4, 1)
    seen = kinds_during(gcs, 1.5)
    assert {"SYS_STATUS", "GPS_RAW_INT", "GLOBAL_POSITION_INT", "ATTITUDE", "EKF_STATUS_REPORT",
            "BATTERY_STATUS", "MISSION_CURRENT"} <= seen and "EXTENDED_SYS_STATE" not in seen
    assert gcs.stream("EXTENDED_SYS_STATE", 2.0) == mav.MAV_RESULT_ACCEPTED   # only by its own interval
    gcs.recv("EXTENDED_SYS_STATE", 5)
    gcs.conn.mav.request_data_stream_send(1, 1, mav.MAV_DATA_STREAM_ALL, 0, 0)    # groups off
    assert "GLOBAL_POSITION_INT" not in kinds_during(gcs, 1.0) - kinds_during(gcs, 0.2)


def test_no_position_before_the_ekf_origin_then_no_arming_before_an_absolute_position(make_drone_and_gcs):
    # origin at 6 s, arming at 30 s: 3 s of wall time between them at 8x
    drone, gcs = make_drone_and_gcs(DroneSpec(estimator={"gps_fix_s": 2.0, "origin_s": 6.0, "arm_ready_s": 30.0}))
    gcs.ask_streams()
    pos = gcs.recv("GLOBAL_POSITION_INT")
    if drone.autopilot.position_ok:
        pytest.skip("the vehicle's EKF origin came before the first position message (machine too slow)")
    assert (pos.lat, pos.lon, pos.alt) == (0, 0, 0)                          # what ArduCopter sends
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED) == mav.MAV_RESULT_DENIED
    assert any("Mode change to GUIDED failed: requires position" in t for t in gcs.texts)
    assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION) == mav.MAV_RESULT_ACCEPTED
    with pytest.raises(AssertionError):                                      # accepted, but there is no home yet
        gcs.recv("HOME_POSITION", 0.3)
    fix = gcs.wait_origin()                                                  # then the EKF has an origin
    assert fix.lat != 0 and drone.autopilot.home_set
    assert any("origin set" in t for t in gcs.texts)
    home(gcs)
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED) == mav.MAV_RESULT_ACCEPTED
    ekf = gcs.recv("EKF_STATUS_REPORT")
    if drone.autopilot.ekf_ready:
        pytest.skip("the vehicle's EKF was ready before the test could try (machine too slow)")
    assert ekf.flags & mav.ESTIMATOR_POS_HORIZ_REL and not ekf.flags & mav.ESTIMATOR_POS_HORIZ_ABS
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_DENIED     # in GUIDED, and refused
    assert "Arm: Need Position Estimate" in gcs.texts
    gcs.wait_ready()
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED


def test_takeoff_needs_guided_and_armed(ready_drone):
    _drone, gcs = ready_drone
    assert gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == mav.MAV_RESULT_DENIED
    assert any("GUIDED" in t for t in gcs.texts)
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == mav.MAV_RESULT_DENIED
    assert any("not armed" in t for t in gcs.texts)


def test_a_position_target_while_still_landed_cancels_the_takeoff(ready_drone):
    drone, gcs = ready_drone
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == mav.MAV_RESULT_ACCEPTED
    # At once (as fleetd's escort did, 0.3 s after the take-off): the vehicle is still landed.
    gcs.conn.mav.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                    5, 5, -15, 0, 0, 0, 0, 0, 0, 0, 0)
    gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, 30,
             "the vehicle to disarm by itself")
    assert drone.autopilot.state.z == 0.0                                    # it never left the ground


def home(gcs):
    assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION) == mav.MAV_RESULT_ACCEPTED
    return gcs.recv("HOME_POSITION", 5)


def test_auto_on_the_ground_waits_for_mission_start_and_home_moves_at_arming(ready_drone):
    drone, gcs = ready_drone
    home0 = home(gcs)
    upload(gcs, drone.frame, [(0.0, 10.0, 8.0)], takeoff=8.0, end=mav.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    x0 = drone.autopilot.state.x
    drone.bystander(lambda ap, now: setattr(ap, "state", ap.state.__class__(
        ap.state.x + 3.0, ap.state.y, 0.0, yaw=ap.state.yaw)) is None)      # pushed 3 m east on the ground
    # the push runs in the vehicle's own loop: arm only once it has (a busy machine had armed first)
    wait_for(lambda: drone.autopilot.state.x > x0 + 2.9, 20, "the push east")
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    moved = home(gcs)
    assert (moved.latitude, moved.longitude) != (home0.latitude, home0.longitude)
    hx, hy, _ = drone.frame.to_local(moved.latitude / 1e7, moved.longitude / 1e7, 0)
    assert math.dist((hx, hy), (drone.autopilot.state.x, drone.autopilot.state.y)) < 0.1   # where it armed
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, int(Mode.AUTO)) == mav.MAV_RESULT_ACCEPTED
    time.sleep(0.5)                                                          # 4 simulated seconds
    assert drone.autopilot.state.z == 0.0 and drone.autopilot.armed          # AUTO alone: nothing
    assert gcs.command(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_ACCEPTED
    gcs.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT" and m.relative_alt > 7000, 30, "the mission's climb")
    # The RTL item is flown inside AUTO: the mode never reads RTL, to the landing and disarm.
    modes = set()
    gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and modes.add(m.custom_mode) is None
             and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, 90, "the return, landing and disarm")
    assert modes == {int(Mode.AUTO)}
    assert math.dist((drone.autopilot.state.x, drone.autopilot.state.y), (hx, hy)) < 1.0


def test_set_home(ready_drone):
    drone, gcs = ready_drone
    lat, lon, _ = drone.frame.to_geodetic(4.0, -2.0, 0.0)
    # COMMAND_INT, as positions should go: COMMAND_LONG's float32 degrees are ~0.3 m coarse here.
    gcs.conn.mav.command_int_send(1, 1, mav.MAV_FRAME_GLOBAL, mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, 0,
                                  int(round(lat * 1e7)), int(round(lon * 1e7)), drone.frame.alt_m)
    assert gcs.recv("COMMAND_ACK", cond=lambda m: m.command == mav.MAV_CMD_DO_SET_HOME).result == \
        mav.MAV_RESULT_ACCEPTED
    h = home(gcs)
    assert math.dist(drone.frame.to_local(h.latitude / 1e7, h.longitude / 1e7, 0)[:2], (4.0, -2.0)) < 0.05
    assert gcs.command(mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0, 0, 0) == mav.MAV_RESULT_DENIED     # not a place


def test_gcs_failsafe_is_off_by_default(ready_drone):
    _drone, gcs = ready_drone
    gcs.conn.mav.param_request_read_send(1, 1, b"FS_GCS_ENABLE", -1)
    assert gcs.recv("PARAM_VALUE", cond=lambda m: m.param_id == "FS_GCS_ENABLE").param_value == 0.0


def test_bad_commands_are_refused_with_the_right_ack(ready_drone):
    _drone, gcs = ready_drone
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, 77) == mav.MAV_RESULT_DENIED      # no such mode
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 5) == mav.MAV_RESULT_DENIED       # out of range
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 9000) == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_DO_CHANGE_SPEED, 1, 500) == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_DO_SET_ROI_LOCATION) == mav.MAV_RESULT_UNSUPPORTED
    assert gcs.command(31337) == mav.MAV_RESULT_UNSUPPORTED


def test_garbage_on_the_link_does_not_stop_the_vehicle(drone_and_gcs):
    drone, gcs = drone_and_gcs
    # Raw garbage and a truncated MAVLink 2 frame straight at the vehicle's socket.
    addr = drone.vehicle.conn.port.getsockname()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        for junk in (b"\x00" * 40, b"\xfd\x09\x00\x00\x00\xff\xbe", bytes(range(256))):
            s.sendto(junk, addr)
    # A frame cut short can swallow the next datagram, as on a real vehicle: the GCS retries.
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert drone.vehicle.bad_messages > 0    # the junk was seen and counted, never raised


def test_guided_flight_local_target_and_rtl(ready_drone):
    drone, gcs = ready_drone
    takeoff(gcs, 8.0)
    # 20 m north, 10 m east, 12 m up in LOCAL_NED (x north, y east, z down).
    gcs.conn.mav.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                    20, 10, -12, 0, 0, 0, 0, 0, 0, 0, 0)
    gcs.wait(lambda m: m.get_type() == "LOCAL_POSITION_NED" and math.hypot(m.x - 20, m.y - 10) < 0.5
             and abs(m.z + 12) < 0.5, 40, "the local target")
    s = drone.autopilot.state
    assert math.hypot(s.x - 10, s.y - 20) < 0.6     # ENU: east 10, north 20
    assert gcs.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH) == mav.MAV_RESULT_ACCEPTED
    gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED, 90,
             "RTL to land and disarm")
    hx, hy, _ = drone.autopilot.home
    assert math.hypot(drone.autopilot.state.x - hx, drone.autopilot.state.y - hy) < 1.0


def upload(gcs, frame, pts, takeoff=None, end=mav.MAV_CMD_NAV_LAND) -> None:
    """A mission (home as item 0, as ArduPilot numbers it) over the mission protocol."""
    items = [(mav.MAV_CMD_NAV_WAYPOINT, 0, 0, 0)]
    if takeoff is not None:
        items.append((mav.MAV_CMD_NAV_TAKEOFF, 0, 0, takeoff))
    for x, y, z in pts:
        lat, lon, _ = frame.to_geodetic(x, y, 0)
        items.append((mav.MAV_CMD_NAV_WAYPOINT, int(lat * 1e7), int(lon * 1e7), z))
    items.append((end, 0, 0, 0))
    gcs.conn.mav.mission_count_send(1, 1, len(items), mav.MAV_MISSION_TYPE_MISSION)
    while True:
        msg = gcs.recv(["MISSION_REQUEST_INT", "MISSION_ACK"], 10)
        if msg.get_type() == "MISSION_ACK":
            assert msg.type == mav.MAV_MISSION_ACCEPTED
            return
        cmd, lat, lon, alt = items[msg.seq]
        gcs.conn.mav.mission_item_int_send(1, 1, msg.seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1,
                                           0, 0, 0, 0, lat, lon, alt, mav.MAV_MISSION_TYPE_MISSION)


def test_mission_upload_and_auto(ready_drone):
    drone, gcs = ready_drone
    upload(gcs, drone.frame, [(0.0, 15.0, 10.0), (15.0, 15.0, 10.0)], takeoff=10.0)
    assert len(drone.autopilot.mission) == 4
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_ACCEPTED     # AUTO, and go
    reached = set()
    while 3 not in reached:
        reached.add(gcs.recv("MISSION_ITEM_REACHED", 60).seq)
    assert {1, 2, 3} <= reached
    gcs.wait(lambda m: m.get_type() == "EXTENDED_SYS_STATE" and m.landed_state == mav.MAV_LANDED_STATE_ON_GROUND
             and not drone.autopilot.armed, 60, "the mission's landing")
    assert math.hypot(drone.autopilot.state.x - 15, drone.autopilot.state.y - 15) < 1.0


def test_message_interval_and_request_message(drone_and_gcs):
    drone, gcs = drone_and_gcs
    assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_BATTERY_STATUS, -1) == mav.MAV_RESULT_ACCEPTED
    assert drone.vehicle.rates[mav.MAVLINK_MSG_ID_BATTERY_STATUS] == 0.0
    assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 20000) == mav.MAV_RESULT_ACCEPTED
    assert drone.vehicle.rates[mav.MAVLINK_MSG_ID_ATTITUDE] == 50.0
    assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100000) == mav.MAV_RESULT_DENIED
    assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == mav.MAV_RESULT_ACCEPTED
    av = gcs.recv("AUTOPILOT_VERSION")
    assert av.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 and av.flight_sw_version >> 24 == 4
    assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION) == mav.MAV_RESULT_ACCEPTED
    gcs.recv("HOME_POSITION")


def test_parameters(drone_and_gcs):
    drone, gcs = drone_and_gcs
    gcs.conn.mav.param_request_read_send(1, 1, b"FS_GCS_TIMEOUT", -1)
    assert gcs.recv("PARAM_VALUE", cond=lambda m: m.param_id == "FS_GCS_TIMEOUT").param_value == 5.0
    gcs.conn.mav.param_set_send(1, 1, b"FS_GCS_TIMEOUT", 3.0, mav.MAV_PARAM_TYPE_REAL32)
    assert gcs.recv("PARAM_VALUE", cond=lambda m: m.param_id == "FS_GCS_TIMEOUT").param_value == 3.0
    gcs.conn.mav.param_set_send(1, 1, b"FS_GCS_ENABLE", 42.0, mav.MAV_PARAM_TYPE_REAL32)   # not an allowed action
    assert gcs.recv("PARAM_VALUE", cond=lambda m: m.param_id == "FS_GCS_ENABLE").param_value == 0.0
    assert any("refused" in t for t in gcs.texts)
    gcs.conn.mav.param_request_list_send(1, 1)
    names = {gcs.recv("PARAM_VALUE").param_id for _ in range(len(drone.autopilot.params.names))}
    assert "RTL_ALT" in names and "WPNAV_SPEED" in names


def test_gcs_heartbeat_loss_triggers_rtl(ready_drone):
    drone, gcs = ready_drone
    gcs.conn.mav.param_set_send(1, 1, b"FS_GCS_ENABLE", 1.0, mav.MAV_PARAM_TYPE_REAL32)   # off by default
    gcs.recv("PARAM_VALUE", cond=lambda m: m.param_id == "FS_GCS_ENABLE")
    gcs.conn.mav.param_set_send(1, 1, b"FS_GCS_TIMEOUT", 3.0, mav.MAV_PARAM_TYPE_REAL32)
    gcs.recv("PARAM_VALUE", cond=lambda m: m.param_id == "FS_GCS_TIMEOUT")
    takeoff(gcs, 6.0)
    t_last = drone.now
    hb = gcs.recv("HEARTBEAT", 30, cond=lambda m: m.custom_mode == RTL, beat=False)   # stop beating
    assert hb.custom_mode == RTL
    assert drone.autopilot.gcs_failsafe
    assert 3.0 <= drone.now - t_last <= 3.0 + 1.5   # simulated seconds, within the heartbeat spacing
    assert any("GCS Failsafe" in t for t in gcs.texts)


def test_command_int_reposition_and_global_target(ready_drone):
    drone, gcs = ready_drone
    takeoff(gcs, 8.0)
    lat, lon, _ = drone.frame.to_geodetic(-10.0, 5.0, 0.0)
    gcs.conn.mav.command_int_send(1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION, 0, 0,
                                  -1, 0, 0, math.nan, int(lat * 1e7), int(lon * 1e7), 9.0)
    assert gcs.recv("COMMAND_ACK", cond=lambda m: m.command == mav.MAV_CMD_DO_REPOSITION).result == \
        mav.MAV_RESULT_ACCEPTED
    gcs.wait(lambda m: m.get_type() == "LOCAL_POSITION_NED" and math.hypot(m.y + 10, m.x - 5) < 0.5, 40, "reposition")
    lat, lon, _ = drone.frame.to_geodetic(3.0, -2.0, 0.0)
    gcs.conn.mav.set_position_target_global_int_send(0, 1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b110111111000,
                                                     int(lat * 1e7), int(lon * 1e7), 7.0, 0, 0, 0, 0, 0, 0, 0, 0)
    gcs.wait(lambda m: m.get_type() == "LOCAL_POSITION_NED" and math.hypot(m.y - 3, m.x + 2) < 0.5
             and abs(m.z + 7) < 0.5, 40, "the global target")
    # A reposition to a place that is not one is refused.
    gcs.conn.mav.command_int_send(1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION, 0, 0,
                                  -1, 0, 0, math.nan, int(95 * 1e7), 0, 9.0)
    assert gcs.recv("COMMAND_ACK", cond=lambda m: m.command == mav.MAV_CMD_DO_REPOSITION).result == mav.MAV_RESULT_DENIED


def test_mission_download_and_clear(drone_and_gcs):
    drone, gcs = drone_and_gcs
    lat, lon, _ = drone.frame.to_geodetic(5.0, 5.0, 0.0)
    items = [(mav.MAV_CMD_NAV_WAYPOINT, 0, 0, 0), (mav.MAV_CMD_NAV_WAYPOINT, int(lat * 1e7), int(lon * 1e7), 12.0)]
    gcs.conn.mav.mission_count_send(1, 1, len(items), mav.MAV_MISSION_TYPE_MISSION)
    while (msg := gcs.recv(["MISSION_REQUEST_INT", "MISSION_ACK"])).get_type() != "MISSION_ACK":
        cmd, la, lo, alt = items[msg.seq]
        gcs.conn.mav.mission_item_int_send(1, 1, msg.seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1,
                                           0, 0, 0, 0, la, lo, alt, mav.MAV_MISSION_TYPE_MISSION)
    gcs.conn.mav.mission_request_list_send(1, 1, mav.MAV_MISSION_TYPE_MISSION)
    assert gcs.recv("MISSION_COUNT").count == 2
    gcs.conn.mav.mission_request_int_send(1, 1, 1, mav.MAV_MISSION_TYPE_MISSION)
    item = gcs.recv("MISSION_ITEM_INT", cond=lambda m: m.seq == 1)
    assert (item.x, item.y, item.z) == (int(lat * 1e7), int(lon * 1e7), 12.0)
    gcs.conn.mav.mission_clear_all_send(1, 1, mav.MAV_MISSION_TYPE_MISSION)
    assert gcs.recv("MISSION_ACK").type == mav.MAV_MISSION_ACCEPTED and drone.autopilot.mission == []
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, CUSTOM, int(Mode.AUTO)) == mav.MAV_RESULT_DENIED   # no mission
