import dataclasses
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


def booted(spec: DroneSpec | None = None) -> tuple[Autopilot, float]:
    """A vehicle ready to arm (past DroneSpec's estimator timeline), landed and disarmed."""
    spec = spec or DroneSpec()
    ap = Autopilot(spec)
    return ap, fly(ap, spec.estimator.arm_ready_s + 0.5)


def taking_off(alt=10.0, after_s=0.0) -> tuple[Autopilot, float]:
    """GUIDED, armed, NAV_TAKEOFF to ``alt``, ``after_s`` later."""
    ap, t = booted()
    ap.set_mode(Mode.GUIDED)
    ap.arm(t)
    ap.takeoff(alt)
    return ap, fly(ap, after_s, t0=t)


def airborne(alt=10.0) -> tuple[Autopilot, float]:
    return taking_off(alt, 8.0)


def test_boots_landed_disarmed_in_stabilize():
    ap = Autopilot(DroneSpec())
    assert ap.mode is Mode.STABILIZE and not ap.armed and ap.state.on_ground and ap.land_complete


def test_no_position_no_home_and_no_position_modes_before_the_ekf_origin():
    spec = DroneSpec()
    ap = Autopilot(spec)
    t = fly(ap, spec.estimator.gps_fix_s + 0.1)
    assert ap.gps_fixed and not ap.position_ok and not ap.home_set
    with pytest.raises(CommandDenied, match="Mode change to GUIDED failed: requires position"):
        ap.set_mode(Mode.GUIDED)
    ap.arm(t)                                   # STABILIZE does not need a position
    ap.disarm()
    ap.mode = Mode.LOITER                       # (as if the position was lost in a position mode)
    with pytest.raises(CommandDenied, match="Arm: Need Position Estimate"):
        ap.arm(t)
    ap.mode = Mode.STABILIZE
    texts = []
    for _ in range(int((spec.estimator.origin_s - t) / 0.02) + 2):
        t += 0.02
        texts += [text for _, text in ap.step(t, 0.02).texts]
    assert ap.position_ok and ap.home_set and "EKF3 IMU0 origin set" in texts
    ap.set_mode(Mode.GUIDED)                    # a position: GUIDED is allowed ...
    assert not ap.ekf_ready
    with pytest.raises(CommandDenied, match="Arm: Need Position Estimate"):
        ap.arm(t)                               # ... arming in it not yet (what fleetd met: 409, left in GUIDED)
    t = fly(ap, spec.estimator.arm_ready_s - t + 0.1, t0=t)
    ap.arm(t)
    assert ap.armed


def test_arming_rules_and_home_moves_to_each_arming_point():
    ap, t = booted()
    ap.mission = [MissionItem(ItemKind.WAYPOINT, 0, 0, 10)]
    ap.set_mode(Mode.AUTO)
    with pytest.raises(CommandDenied, match="not armable"):
        ap.arm(t)
    ap.set_mode(Mode.LOITER)
    ap.state = dataclasses.replace(ap.state, x=7.0, y=3.0)   # carried somewhere else, still landed
    ap.arm(t)
    assert ap.armed and ap.home[:2] == (7.0, 3.0)


def test_a_position_target_while_still_landed_cancels_the_takeoff_and_it_disarms():
    """What fleetd met on ArduCopter: escort setpoints 0.3 s after NAV_TAKEOFF."""
    ap, t = taking_off(10.0, 0.3)
    assert ap.land_complete and ap.taking_off       # still spooling up
    ap.goto(5.0, 5.0, 15.0)
    t = fly(ap, 5.0, t0=t)
    assert ap.armed and ap.state.z == 0.0           # sits on the ground
    fly(ap, ap.params.get("DISARM_DELAY") + 1.0, t0=t)
    assert not ap.armed


def test_a_position_target_once_airborne_is_flown():
    ap, t = taking_off(10.0, 2.5)
    assert not ap.land_complete and ap.state.z > 0.5
    ap.goto(5.0, 5.0, 15.0)
    fly(ap, 20.0, t0=t)
    assert math.dist((ap.state.x, ap.state.y, ap.state.z), (5.0, 5.0, 15.0)) < 0.5


def mission(*items):
    return [MissionItem(ItemKind.TAKEOFF, math.nan, math.nan, 8.0)] + list(items)


def test_auto_on_the_ground_waits_for_mission_start_then_disarms_unstarted():
    ap, t = booted()
    ap.set_mission([MissionItem(ItemKind.WAYPOINT, 0.0, 10.0, 8.0)])
    ap.set_mode(Mode.GUIDED)
    ap.arm(t)
    with pytest.raises(CommandDenied, match="init failed"):
        ap.set_mode(Mode.AUTO)                      # armed on the ground: needs a take-off first
    ap.set_mission(mission(MissionItem(ItemKind.WAYPOINT, 0.0, 10.0, 8.0)))
    ap.set_mode(Mode.AUTO)
    t = fly(ap, 5.0, t0=t)
    assert ap.armed and ap.state.z == 0.0           # AUTO alone does not start the mission
    fly(ap, ap.params.get("DISARM_DELAY") + 1.0, t0=t)
    assert not ap.armed                             # and the vehicle disarms itself


def test_mission_start_flies_it_and_the_rtl_item_is_flown_inside_auto():
    ap, t = booted()
    ap.set_mission(mission(MissionItem(ItemKind.WAYPOINT, 10.0, 10.0, 8.0), MissionItem(ItemKind.RTL)))
    ap.set_mode(Mode.GUIDED)
    ap.arm(t)
    home = ap.home
    ap.set_mode(Mode.AUTO)
    ap.mission_start()
    modes = set()
    for _ in range(int(90 / 0.02)):
        t = fly(ap, 0.02, t0=t)
        modes.add(ap.mode)
        if not ap.armed:
            break
    assert modes == {Mode.AUTO}                     # the RTL item never changes the mode
    assert not ap.armed and ap.state.on_ground and math.dist((ap.state.x, ap.state.y), home[:2]) < 1.0
    assert ap.mission_index == len(ap.mission)


def test_takeoff_and_disarm_in_flight():
    ap, t = airborne(10.0)
    assert ap.state.z == pytest.approx(10.0, abs=0.3) and ap.flying
    with pytest.raises(CommandDenied, match="flying"):
        ap.disarm()
    ap.disarm(force=True)
    assert not ap.armed


def test_auto_disarm_after_the_delay_on_the_ground():
    ap, t = booted()
    ap.set_mode(Mode.GUIDED)
    ap.arm(t)
    t = fly(ap, 9.0, t0=t)
    assert ap.armed
    fly(ap, 2.0, t0=t)
    assert not ap.armed


def test_battery_failsafe_returns_home():
    spec = DroneSpec(battery=BatterySpec(capacity_mah=1300, initial_charge=1.0, hover_current_a=60.0))
    ap, t = booted(spec)
    ap.set_mode(Mode.GUIDED)
    ap.arm(t)
    ap.takeoff(10.0)
    t = fly(ap, 25.0, t0=t)   # 300 mAh at 60 A: 18 s, then below BATT_LOW_MAH = 1000
    assert ap.battery_failsafe and ap.mode is Mode.RTL
    fly(ap, 60.0, t0=t)
    assert not ap.armed and math.dist((ap.state.x, ap.state.y), spec.home_m) < 1.0


def test_gcs_failsafe_is_off_by_default_as_on_arducopter():
    ap, t = airborne(8.0)
    assert ap.params.get("FS_GCS_ENABLE") == 0
    fly(ap, 10.0, t0=t, gcs=False)
    assert not ap.gcs_failsafe and ap.mode is Mode.GUIDED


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
    ap, t = booted()
    ap.set_mode(Mode.GUIDED)
    ap.arm(t)
    ap.takeoff(10.0)
    ap.set_mode(Mode.GUIDED)
    fly(ap, 15.0, t0=t)
    assert ap.armed and ap.state.z > 9.0


def test_scenario_params_are_set_at_boot_and_bad_ones_named():
    from pydantic import ValidationError

    ap = Autopilot(DroneSpec(params={"FS_GCS_ENABLE": 1}))
    assert ap.params.get("FS_GCS_ENABLE") == 1
    with pytest.raises(ValidationError, match="drone.params.FS_GCS_ENABLE"):
        DroneSpec(params={"FS_GCS_ENABLE": 7})
    with pytest.raises(ValidationError, match="unknown parameter"):
        DroneSpec(params={"NOPE": 1})
