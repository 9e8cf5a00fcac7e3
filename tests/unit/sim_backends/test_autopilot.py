import math

import pytest

from sim_backends.world.autopilot import (
    Autopilot,
    CommandDenied,
    ItemKind,
    MissionItem,
    Mode,
)
from sim_backends.models.battery import BatteryState, drain
from sim_backends.models.drone_dynamics import DroneLimits, DroneState, step
from sim_backends.config.scenario import BatterySpec, DroneSpec


def fly(ap: Autopilot, seconds: float, t0: float = 0.0, dt: float = 0.02, gcs: bool = True) -> float:
    t = t0
    for _ in range(int(round(seconds / dt))):
        t += dt
        if gcs:
            ap.gcs_heartbeat(t)
        ap.step(t, dt)
    return t


def airborne(alt=10.0) -> tuple[Autopilot, float]:
    ap = Autopilot(DroneSpec())
    ap.set_mode(Mode.GUIDED)
    ap.arm(0.0)
    ap.takeoff(alt)
    return ap, fly(ap, 8.0)


def test_boots_landed_disarmed_in_stabilize():
    ap = Autopilot(DroneSpec())
    assert ap.mode is Mode.STABILIZE and not ap.armed and ap.state.on_ground


def test_arming_rules():
    ap = Autopilot(DroneSpec())
    ap.mission = [MissionItem(ItemKind.WAYPOINT, 0, 0, 10)]
    ap.set_mode(Mode.AUTO)
    with pytest.raises(CommandDenied, match="not armable"):
        ap.arm(0.0)
    ap.set_mode(Mode.LOITER)
    ap.arm(0.0)
    assert ap.armed


def test_takeoff_and_disarm_in_flight():
    ap, t = airborne(10.0)
    assert ap.state.z == pytest.approx(10.0, abs=0.3) and ap.flying
    with pytest.raises(CommandDenied, match="flying"):
        ap.disarm()
    ap.disarm(force=True)
    assert not ap.armed


def test_auto_disarm_after_the_delay_on_the_ground():
    ap = Autopilot(DroneSpec())
    ap.set_mode(Mode.GUIDED)
    ap.arm(0.0)
    fly(ap, 9.0)
    assert ap.armed
    fly(ap, 2.0, t0=9.0)
    assert not ap.armed


def test_battery_failsafe_returns_home():
    spec = DroneSpec(battery=BatterySpec(capacity_mah=1300, initial_charge=1.0, hover_current_a=60.0))
    ap = Autopilot(spec)
    ap.set_mode(Mode.GUIDED)
    ap.arm(0.0)
    ap.takeoff(10.0)
    t = fly(ap, 25.0)   # 300 mAh at 60 A: 18 s, then below BATT_LOW_MAH = 1000
    assert ap.battery_failsafe and ap.mode is Mode.RTL
    fly(ap, 60.0, t0=t)
    assert not ap.armed and math.dist((ap.state.x, ap.state.y), spec.home_m) < 1.0


def test_gcs_failsafe_only_after_a_gcs_was_seen_and_loiter_by_parameter():
    ap, t = airborne(8.0)
    assert ap.params.set("FS_GCS_ENABLE", 100) is None
    t = fly(ap, 4.0, t0=t, gcs=False)
    assert not ap.gcs_failsafe
    t = fly(ap, 2.0, t0=t, gcs=False)
    assert ap.gcs_failsafe and ap.mode is Mode.LOITER
    ap.gcs_heartbeat(t)
    assert not ap.gcs_failsafe


def test_parameters_refuse_out_of_range_values():
    ap = Autopilot(DroneSpec())
    assert "refused" in ap.params.set("FS_GCS_TIMEOUT", 0.5)
    assert "refused" in ap.params.set("BATT_FS_LOW_ACT", 7)
    assert "unknown" in ap.params.set("NOPE", 1)
    assert ap.params.get("FS_GCS_TIMEOUT") == 5


def test_dynamics_respect_the_limits():
    lim = DroneLimits(speed=5.0, accel=2.0, climb=2.0, descent=1.0, yaw_rate=1.0)
    s = DroneState(0, 0, 10)
    for _ in range(700):
        prev = s
        s = step(s, (100.0, 0.0, -100.0), 3.0, lim, 0.02)
        dv = math.dist((s.vx, s.vy, s.vz), (prev.vx, prev.vy, prev.vz))
        assert s.z == 0.0 or dv <= 2.0 * 0.02 + 1e-9   # touching the ground stops it at once
        assert math.hypot(s.vx, s.vy) <= 5.0 + 1e-9 and s.vz >= -1.0 - 1e-9
    assert s.z == 0.0 and s.vz == 0.0                 # stopped by the ground


def test_battery_drains_with_current():
    b = BatteryState(5000, 0, 4)
    b2 = drain(b, 18.0, 3600.0 / 18.0)   # 1000 mAh
    assert b2.consumed_mah == pytest.approx(1000.0) and b2.remaining == pytest.approx(0.8)
    assert b2.voltage_v < b.voltage_v


def test_asking_for_the_current_mode_does_not_cancel_a_takeoff():
    """A GCS that re-sends GUIDED right after TAKEOFF (its telemetry still showing the old mode)
    must not leave the vehicle armed on the ground until it auto-disarms."""
    ap = Autopilot(DroneSpec())
    ap.set_mode(Mode.GUIDED)
    ap.arm(0.0)
    ap.takeoff(10.0)
    ap.set_mode(Mode.GUIDED)
    fly(ap, 15.0)
    assert ap.armed and ap.state.z > 9.0
