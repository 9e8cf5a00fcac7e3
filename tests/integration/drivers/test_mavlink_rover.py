"""The ``mavlink`` driver against the simulator's ArduPilot Rover over real MAVLink 2 (UDP): Rover's
conventions (nothing streamed unasked, GUIDED and arming refused before the EKF has a position),
body-frame speed and turn rate, failsafes and someone else's hand as faults, signing."""
import math
import os
import threading
import time

import pytest

from agents.config import AgentConfig
from agents.drivers.driver import DriverContext, driver_factory
from agents.drivers.mavlink_io import mav, mavutil
from sim_backends.config.scenario import HardwareSpec
from sim_backends.config.process_configs import rover_system_id
from sim_backends.runtime.server import SimServer
from tests.conftest import free_port, wait_for
from tests.integration.drivers.harnesses import WorldClock, scenario_with


class Rig:
    def __init__(self, bus_mesh, tmp_path, sim_key=None, driver_key=None, gps_fix_s=0.3, origin_s=0.6,
                 ready_timeout_s=30.0):
        self.port = free_port()
        self.sc = scenario_with(HardwareSpec(kind="mavlink_rover", gps_fix_s=gps_fix_s, origin_s=origin_s))
        self.server = SimServer(self.sc, bus_mesh.config(), speed_factor=1.0,
                                rover_urls={"r1": f"udpin:127.0.0.1:{self.port}"}, rover_signing_key=sim_key)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        self.rover = self.server.hardware["r1"]
        self.driver = None
        self.key_file = None
        if driver_key is not None:
            self.key_file = tmp_path / "driver.key"
            self.key_file.write_text(driver_key.hex())
        self.ready_timeout_s = ready_timeout_s

    def now(self):
        return self.server.world.t

    def start_driver(self):
        o = self.sc.world.origin
        table = {"url": f"udpout:127.0.0.1:{self.port}", "target_system": rover_system_id(self.sc, "r1"),
                 "ready_timeout_s": self.ready_timeout_s}
        if self.key_file is not None:
            table["signing_key_file"] = str(self.key_file)
        cfg = AgentConfig(robot_id="r1", origin={"lat_deg": o.lat_deg, "lon_deg": o.lon_deg, "alt_m": o.alt_m},
                          driver={"name": "mavlink", "mavlink": table})
        self.driver = driver_factory("mavlink")(DriverContext(cfg, None, WorldClock(self)))
        return self.driver

    def drive(self, v, omega, seconds):
        from agents.wire.messages import VelocityCommand

        end = time.monotonic() + seconds
        while time.monotonic() < end:
            t = self.now()
            self.driver.set_velocity(VelocityCommand(stamp_s=t, deadline_s=t + 0.5, robot_id="r1", v_mps=v,
                                                     omega_radps=omega))
            time.sleep(0.04)

    def close(self):
        if self.driver is not None:
            self.driver.close()
        self.server.close()
        self.thread.join(5)


@pytest.fixture
def rig(bus_mesh, tmp_path):
    rigs = []

    def make(**kw):
        r = Rig(bus_mesh, tmp_path, **kw)
        rigs.append(r)
        return r
    yield make
    for r in rigs:
        r.close()


def test_the_rover_streams_nothing_unasked_and_refuses_guided_and_arming_before_its_ekf(rig):
    r = rig(gps_fix_s=2.0, origin_s=4.0)
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{r.port}", source_system=255, source_component=190,
                                     dialect="ardupilotmega")
    try:
        got = set()
        deadline = time.monotonic() + 1.5
        while time.monotonic() < deadline:
            gcs.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            m = gcs.recv_match(blocking=True, timeout=0.1)
            if m is not None:
                got.add(m.get_type())
        assert got == {"HEARTBEAT"}, f"unasked, only the heartbeat: got {got}"
        sysid = rover_system_id(r.sc, "r1")
        gcs.mav.command_long_send(sysid, 1, mav.MAV_CMD_DO_SET_MODE, 0, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 15,
                                  0, 0, 0, 0, 0)
        texts, ack = [], None
        deadline = time.monotonic() + 3
        while ack is None and time.monotonic() < deadline:
            m = gcs.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True, timeout=0.2)
            if m is not None and m.get_type() == "STATUSTEXT":
                texts.append(m.text)
            elif m is not None:
                ack = m
        assert ack is not None and ack.result == mav.MAV_RESULT_DENIED
        assert any("GUIDED requires position" in t for t in texts)
        assert r.rover.ap.mode.name == "MANUAL"
    finally:
        gcs.close()


def test_the_driver_asks_its_streams_engages_and_drives_in_the_body_frame(rig):
    r = rig()
    d = r.start_driver()
    wait_for(lambda: d.link.engaged, 30, "GUIDED and armed")
    asked = {mid for mid, hz in r.rover.face.rates.items() if hz > 0}
    assert {mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_GPS_RAW_INT,
            mav.MAVLINK_MSG_ID_SYS_STATUS} <= asked
    assert r.rover.ap.mode.name == "GUIDED" and r.rover.ap.armed
    yaw0 = r.server.world.robots["r1"].state.yaw
    r.drive(0.0, 0.5, 2.0)                       # counter-clockwise yaw rate: the robot turns left
    assert r.server.world.robots["r1"].state.yaw - yaw0 > 0.4
    x0, y0 = r.server.world.robots["r1"].state.x, r.server.world.robots["r1"].state.y
    r.drive(0.5, 0.0, 2.0)
    s = r.server.world.robots["r1"].state
    moved = (s.x - x0, s.y - y0)
    assert math.hypot(*moved) > 0.4 and abs(math.atan2(moved[1], moved[0]) - s.yaw) < 0.2, "forward, along its heading"
    reading = d.read()
    assert reading.battery_v == pytest.approx(12.4, abs=0.05) and reading.gps and reading.odometry
    odo = reading.odometry[-1]
    assert abs(math.remainder(odo.yaw_rad - s.yaw, 2 * math.pi)) < 0.1, "ATTITUDE's NED yaw turned into ENU"


def test_a_pilots_mode_switch_and_a_failsafe_are_faults(rig):
    from sim_backends.world.rover_autopilot import RoverMode

    r = rig()
    d = r.start_driver()
    wait_for(lambda: d.link.engaged, 30, "GUIDED and armed")
    with r.server._lock:
        r.rover.ap.pilot_mode(RoverMode.MANUAL)
    assert "left GUIDED: now MANUAL" in wait_for(lambda: d.read().fault, 10, "the takeover as a fault")
    time.sleep(0.5)
    assert r.rover.ap.mode is RoverMode.MANUAL, "the driver does not fight the pilot"
    d.reclaim()
    wait_for(lambda: d.link.engaged and not d.read().fault, 30, "GUIDED again on the rejoin")
    with r.server._lock:
        r.rover.ap.battery_v = 10.0                # below BATT_LOW_VOLT: the vehicle's battery failsafe
    text = wait_for(lambda: d.read().fault, 10, "the failsafe as a fault")
    assert "Failsafe: Battery" in text or "now HOLD" in text


def test_a_hung_agent_leaves_the_vehicle_in_hold_by_its_gcs_failsafe(rig):
    r = rig()
    d = r.start_driver()
    wait_for(lambda: d.link.engaged, 30, "GUIDED and armed")
    d.link.cycle = lambda: time.sleep(10)           # no more heartbeats, no more targets
    wait_for(lambda: r.rover.ap.mode.name == "HOLD", 20, "FS_GCS: HOLD after FS_GCS_TIMEOUT without heartbeats")
    assert r.rover.ap.failsafe == "GCS"


def test_the_link_lost_is_a_fault(rig):
    r = rig()
    d = r.start_driver()
    wait_for(lambda: d.link.engaged, 30, "GUIDED and armed")
    r.server.close()
    assert "silent" in wait_for(lambda: d.read().fault, 10, "the silent vehicle as a fault")


def test_signed_links_take_only_the_right_key(rig):
    key = os.urandom(32)
    good = rig(sim_key=key, driver_key=key)
    d = good.start_driver()
    wait_for(lambda: d.link.engaged, 30, "engaged over a signed link")
    bad = rig(sim_key=key, driver_key=os.urandom(32), ready_timeout_s=3.0)
    d2 = bad.start_driver()
    text = wait_for(lambda: "not ready" in (t := d2.read().fault or "") and t, 20, "a wrong key: never heard")
    assert "heartbeat" in text
    assert not bad.rover.ap.armed and bad.rover.face.targets == 0


def test_odometry_from_a_vehicle_that_sends_odometry(tmp_path):
    """A vehicle whose odometry comes as ODOMETRY (e.g. wheel encoders fused on the autopilot, or
    a companion's visual odometry relayed): the driver takes its pose, heading and body speed."""
    from agents.runtime.clock import WallClock

    port = free_port()
    vehicle = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=7, source_component=1,
                                         dialect="ardupilotmega")
    stop = threading.Event()
    yaw_ned = math.radians(30.0)           # 30 degrees east of north: ENU yaw 60 degrees

    def run():
        t0 = time.monotonic()
        while not stop.is_set():
            t = time.monotonic() - t0
            vehicle.mav.heartbeat_send(mav.MAV_TYPE_GROUND_ROVER, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                       mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_SAFETY_ARMED, 15,
                                       mav.MAV_STATE_ACTIVE)
            vehicle.mav.gps_raw_int_send(int(t * 1e6), 3, 508197000, -1366000, 10000, 80, 120, 0, 0, 10)
            vehicle.mav.ekf_status_report_send(mav.EKF_POS_HORIZ_ABS | mav.EKF_ATTITUDE, 0, 0, 0, 0, 0)
            q = [math.cos(yaw_ned / 2), 0.0, 0.0, math.sin(yaw_ned / 2)]
            vehicle.mav.odometry_send(int(t * 1e6), mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD,
                                      2.0, 1.0, 0.0, q, 0.5, 0.0, 0.0, 0.0, 0.0, -0.2, [math.nan] * 21,
                                      [math.nan] * 21)
            while vehicle.recv_match(blocking=False) is not None:
                pass
            stop.wait(0.05)
    th = threading.Thread(target=run, daemon=True)
    th.start()
    cfg = AgentConfig(robot_id="r1", origin={"lat_deg": 50.8197, "lon_deg": -0.1366},
                      driver={"name": "mavlink", "mavlink": {"url": f"udpout:127.0.0.1:{port}", "target_system": 7}})
    d = driver_factory("mavlink")(DriverContext(cfg, None, WallClock()))
    try:
        wait_for(lambda: d.link.engaged, 20, "engaged on a vehicle in GUIDED and armed")
        odo = wait_for(lambda: d.read().odometry, 10, "odometry")[-1]
        assert (odo.x_m, odo.y_m) == pytest.approx((1.0, 2.0)), "NED north 2, east 1 -> ENU x 1, y 2"
        assert odo.yaw_rad == pytest.approx(math.radians(60.0), abs=1e-3)
        assert odo.v_mps == pytest.approx(0.5) and odo.omega_radps == pytest.approx(0.2)
    finally:
        d.close()
        stop.set()
        th.join(2)
        vehicle.close()
