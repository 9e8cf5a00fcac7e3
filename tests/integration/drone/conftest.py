"""A simulated drone on a loopback UDP port and a pymavlink ground station talking to it."""
from __future__ import annotations

import time

import pytest

from fleetd.config import OriginConfig
from fleetd.drone.mavlink_io import mav, mavutil
from sim_backends.runtime.drone_runner import SimDrone
from sim_backends.config.scenario import DroneSpec
from tests.conftest import free_port

SPEED = 8.0
# A vehicle whose EKF is ready within 2 simulated seconds, for the tests that are not about its timeline.
QUICK = DroneSpec(estimator={"gps_fix_s": 0.5, "origin_s": 1.0, "arm_ready_s": 2.0})


class Gcs:
    """A minimal ground station over real UDP: heartbeats, commands with ACKs, message waits."""

    def __init__(self, port: int):
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190,
                                               dialect="ardupilotmega")
        self.texts: list[str] = []

    def heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def recv(self, kind: str | list[str], timeout: float = 10.0, cond=None, beat: bool = True):
        deadline = time.monotonic() + timeout
        last_beat = 0.0
        kinds = [kind] if isinstance(kind, str) else kind
        while time.monotonic() < deadline:
            if beat and time.monotonic() - last_beat > 0.25:
                self.heartbeat()
                last_beat = time.monotonic()
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if msg is None:
                continue
            if msg.get_type() == "STATUSTEXT":
                self.texts.append(msg.text)
            if msg.get_type() in kinds and (cond is None or cond(msg)):
                return msg
        raise AssertionError(f"no {kinds} within {timeout} s (texts: {self.texts[-5:]})")

    def command(self, command: int, *params: float, tries: int = 3) -> int:
        """Send a COMMAND_LONG and return its ACK's result, retrying like a real GCS does."""
        p = list(params) + [0.0] * (7 - len(params))
        for attempt in range(tries):
            self.conn.mav.command_long_send(1, 1, command, attempt, *p)
            try:
                return self.recv("COMMAND_ACK", 2.0, cond=lambda m: m.command == command).result
            except AssertionError:
                if attempt == tries - 1:
                    raise
        raise AssertionError("unreachable")

    def stream(self, name: str, hz: float) -> int:
        """Ask for one message at ``hz`` (MAV_CMD_SET_MESSAGE_INTERVAL), as a GCS must with ArduCopter."""
        return self.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, getattr(mav, f"MAVLINK_MSG_ID_{name}"), 1e6 / hz)

    def ask_streams(self) -> None:
        for name in ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "EXTENDED_SYS_STATE", "SYS_STATUS", "GPS_RAW_INT",
                     "EKF_STATUS_REPORT"):
            assert self.stream(name, 10.0) == mav.MAV_RESULT_ACCEPTED

    def wait_origin(self, timeout: float = 30.0):
        """Wait for the EKF origin: the first GLOBAL_POSITION_INT that is not all zeros."""
        return self.recv("GLOBAL_POSITION_INT", timeout, cond=lambda m: m.lat != 0 or m.lon != 0)

    def wait_ready(self, timeout: float = 30.0):
        """Wait until the EKF has an absolute horizontal position: arming in GUIDED is then allowed."""
        return self.recv("EKF_STATUS_REPORT", timeout, cond=lambda m: m.flags & mav.ESTIMATOR_POS_HORIZ_ABS)

    def wait(self, predicate, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.recv(["GLOBAL_POSITION_INT", "HEARTBEAT", "EXTENDED_SYS_STATE", "LOCAL_POSITION_NED"], 5)
            if predicate(msg):
                return msg
        raise AssertionError(f"timed out waiting for {what} (texts: {self.texts[-5:]})")

    def close(self) -> None:
        self.conn.close()


@pytest.fixture
def make_drone_and_gcs():
    made = []

    def make(spec: DroneSpec = QUICK):
        port = free_port()
        gcs = Gcs(port)
        drone = SimDrone(spec, OriginConfig(), f"udpout:127.0.0.1:{port}", speed_factor=SPEED)
        drone.start()
        made.append((drone, gcs))
        gcs.recv("HEARTBEAT", 10)
        return drone, gcs

    yield make
    for drone, gcs in made:
        drone.close()
        gcs.close()


@pytest.fixture
def drone_and_gcs(make_drone_and_gcs):
    """A freshly booted vehicle and a GCS that has asked for nothing yet."""
    return make_drone_and_gcs()


@pytest.fixture
def ready_drone(drone_and_gcs):
    """The vehicle streaming what a GCS asked for, ready to arm."""
    drone, gcs = drone_and_gcs
    gcs.ask_streams()
    gcs.wait_ready()
    return drone, gcs
