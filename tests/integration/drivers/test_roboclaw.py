"""The RoboClaw motor driver (Basicmicro's library) against the emulated controller on a pty,
byte for byte: speeds and the serial timeout it sets, odometry from the encoders, and the
device's failure modes (a bad CRC, a missing reply, an error bit, the cable pulled)."""
import math
import time

import pytest

from agents.config.drivers import RoboClawConfig
from agents.drivers.roboclaw import RoboClawMotor
from agents.runtime.clock import WallClock
from agents.wire.messages import VelocityCommand
from sim_backends.devices.pty_port import PtyPort
from sim_backends.devices.roboclaw import RoboClawEmulator, crc16
from tests.conftest import wait_for

GEOMETRY = {"counts_per_rev": 1440.0, "wheel_diameter_m": 0.15, "track_m": 0.4}
COUNTS_PER_M = 1440.0 / (math.pi * 0.15)


@pytest.fixture
def rig(tmp_path):
    emu = RoboClawEmulator(PtyPort(tmp_path / "roboclaw"), counts_per_m=COUNTS_PER_M, track_m=0.4).start()
    motor = RoboClawMotor(RoboClawConfig(port=str(tmp_path / "roboclaw"), **GEOMETRY), WallClock(), "r3")
    motor.retry_s = 0.2
    motor.start()
    yield emu, motor
    motor.stop()
    emu.close()


def cmd(v, omega=0.0, ttl=0.5):
    t = time.time()
    return VelocityCommand(stamp_s=t, deadline_s=t + ttl, robot_id="r3", v_mps=v, omega_radps=omega)


def test_crc_is_crc16_xmodem():
    assert crc16(b"123456789") == 0x31C3       # the standard check value of CRC-16/XMODEM


def test_open_sets_the_controllers_serial_timeout_and_speeds_go_out_in_counts(rig):
    emu, motor = rig
    wait_for(lambda: emu.timeout_s == 0.5, 10, "the serial timeout set on the controller")
    motor.command(cmd(0.5, 0.5))
    wait_for(lambda: emu.speed[0] != 0, 5, "a speed command")
    left, right = 0.5 - 0.1, 0.5 + 0.1                      # v -/+ omega * track / 2
    assert emu.speed == [pytest.approx(left * COUNTS_PER_M, abs=1), pytest.approx(right * COUNTS_PER_M, abs=1)]
    v, omega, _ = emu.motion()
    assert v == pytest.approx(0.5, abs=0.01) and omega == pytest.approx(0.5, abs=0.01)
    wait_for(lambda: motor.battery_v is not None, 5, "the battery read")
    assert motor.battery_v == pytest.approx(12.3)
    assert motor.version.startswith("USB Roboclaw")


def test_odometry_integrates_the_encoders(rig):
    emu, motor = rig
    wait_for(lambda: motor.drain(), 10, "odometry")
    for _ in range(50):                     # 1 m straight, then a quarter turn on the spot
        emu.on_odometry(0.02, 0.0)
        time.sleep(0.004)
    for _ in range(50):
        emu.on_odometry(0.0, math.pi / 100)
        time.sleep(0.004)
    seen = []

    def turned():
        seen.extend(motor.drain())
        return seen and abs(seen[-1].yaw_rad - math.pi / 2) < 0.01 and seen[-1]
    last = wait_for(turned, 10, "the odometry of the whole motion")
    assert last.x_m == pytest.approx(1.0, abs=0.01) and abs(last.y_m) < 0.01


def test_an_expired_command_sends_zero(rig):
    emu, motor = rig
    motor.command(cmd(0.5, ttl=0.3))
    wait_for(lambda: emu.speed[0] > 0, 5, "the speed")
    wait_for(lambda: emu.speed == [0.0, 0.0], 5, "zero once the command expired")


def test_the_controller_stops_by_itself_when_the_agent_dies(rig):
    emu, motor = rig
    motor.command(cmd(0.5, ttl=60.0))
    wait_for(lambda: emu.speed[0] > 0 and emu.timeout_s == 0.5, 5, "driving, with the serial timeout set")
    motor.cycle = lambda: time.sleep(5)    # the agent hangs (or dies): no stop command, no more packets
    wait_for(lambda: emu.motion()[2], 5, "the controller's own serial timeout to stop the motors")
    assert emu.timed_out >= 1


def test_one_bad_crc_is_retried_and_many_are_a_fault(rig):
    emu, motor = rig
    wait_for(lambda: motor.drain(), 10, "odometry")
    emu.corrupt_replies(1)
    time.sleep(0.5)
    assert motor.fault.text is None and motor.drain(), "one bad reply is read again, no fault"
    emu.corrupt_replies(10_000)
    text = wait_for(lambda: motor.fault.text, 10, "a fault for replies that never check")
    assert "no valid reply" in text
    emu.corrupt_replies(0)
    wait_for(lambda: "rejoin" in (motor.fault.text or ""), 10, "the controller back, the fault latched")
    assert motor.fault.reclaim() and motor.fault.text is None


def test_a_silent_controller_is_a_fault(rig):
    emu, motor = rig
    wait_for(lambda: motor.drain(), 10, "odometry")
    emu.mute_replies(10_000)
    assert "no valid reply" in wait_for(lambda: motor.fault.text, 10, "a fault for no replies")


def test_an_error_bit_is_a_fault_naming_it(rig):
    emu, motor = rig
    wait_for(lambda: motor.drain(), 10, "odometry")
    emu.set_error(0x1000)
    assert "M1 over current" in wait_for(lambda: motor.fault.text, 10, "a fault for the controller's error")
    assert emu.motion()[2], "the controller in error drives nothing"


def test_the_cable_pulled_and_plugged_in_again(rig):
    emu, motor = rig
    wait_for(lambda: motor.drain(), 10, "odometry")
    emu.port.unplug()
    text = wait_for(lambda: motor.fault.text, 10, "a fault for the pulled cable")
    assert "connection lost" in text or "not connected" in text
    emu.port.replug()
    wait_for(lambda: "rejoin" in (motor.fault.text or "") and motor.drain(), 10, "odometry again, the fault latched")
    motor.command(cmd(0.5, ttl=2.0))
    time.sleep(0.3)
    assert emu.speed == [0.0, 0.0], "latched: the motors stay at zero until the rejoin"
    assert motor.fault.reclaim()
    motor.command(cmd(0.5, ttl=2.0))
    wait_for(lambda: emu.speed[0] > 0, 5, "driving after the rejoin")


def test_a_board_with_its_wheel_encoders_alone(tmp_path):
    """The parts driver with only the motor controller (no GPS, no lidar in its config): odometry
    from the encoders, nothing else, no origin needed."""
    from agents.config import AgentConfig
    from agents.drivers.driver import DriverContext, driver_factory

    emu = RoboClawEmulator(PtyPort(tmp_path / "roboclaw"), counts_per_m=COUNTS_PER_M, track_m=0.4).start()
    cfg = AgentConfig(robot_id="r3", driver={"name": "parts", "parts": {"motor": {"port": str(tmp_path / "roboclaw"),
                                                                                  **GEOMETRY}}})
    d = driver_factory("parts")(DriverContext(cfg, None, WallClock()))
    try:
        def moved():
            emu.on_odometry(0.01, 0.0)
            r = d.read()
            return r.odometry and r
        r = wait_for(moved, 10, "odometry from the encoders")
        assert r.gps == [] and r.scan is None and r.fault is None and r.battery_v == pytest.approx(12.3)
    finally:
        d.close()
        emu.close()
