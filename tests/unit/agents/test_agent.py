import pytest

from agents.agent import Agent
from agents.config import AgentConfig
from agents.agent.readings import SensorReadings
from agents.wire.messages import (
    AutomatonInput,
    GroupCommand,
    HaltReason,
    Odometry,
    Pose2D,
    RobotAutomatonState,
    SlotCommand,
    StationHeartbeat,
)

CFG = AgentConfig(robot_id="r2")


def odo(t, x=0.0):
    return SensorReadings(odometry=[Odometry(stamp_s=t, robot_id="r2", x_m=x, y_m=0.0, yaw_rad=0.0, v_mps=0.0, omega_radps=0.0)])


def slot(t, seq, x=5.0, mode=AutomatonInput.TRANSFORM, robot="r2", ttl=0.5):
    return SlotCommand(stamp_s=t, deadline_s=t + ttl, seq=seq, robot_id=robot, mode=mode,
                       target=Pose2D(x_m=x, y_m=0.0, yaw_rad=0.0))


def hb(t, epoch=0):
    return StationHeartbeat(stamp_s=t, station_id="s", coordinator_state="reform", seq=1, epoch=epoch)


def test_without_station_the_robot_holds():
    a = Agent(CFG)
    out = a.step(0.0, odo(0.0))
    assert out.velocity.v_mps == 0.0 and out.state.halt is HaltReason.STATION_LOST


def test_a_valid_command_drives_towards_the_slot():
    a = Agent(CFG)
    a.on_heartbeat(hb(0.0), 0.0)
    assert a.on_command(slot(0.0, 1), 0.0)
    out = a.step(0.04, odo(0.04))
    assert out.state.halt is HaltReason.NONE
    assert out.state.automaton is RobotAutomatonState.REFORMING
    assert out.velocity.v_mps > 0.0
    assert out.velocity.deadline_s == pytest.approx(0.04 + CFG.watchdog.timeout_s)
    assert not out.state.at_slot


def test_command_expiry_stops_the_robot_within_the_timeout():
    a = Agent(CFG)
    a.on_heartbeat(hb(0.0), 0.0)
    a.on_command(slot(0.0, 1), 0.0)
    assert a.step(0.4, odo(0.4)).velocity.v_mps > 0
    for t in (0.6, 0.8):
        a.on_heartbeat(hb(t), t)
    out = a.step(0.8, odo(0.8))
    assert out.velocity.v_mps == 0.0 and out.state.halt is HaltReason.NO_COMMAND


def test_commands_for_others_stale_or_out_of_order_are_rejected():
    a = Agent(CFG)
    a.on_heartbeat(hb(0.0), 0.0)
    assert not a.on_command(slot(0.0, 1, robot="r3"), 0.0)
    assert not a.on_command(slot(0.0, 1), 1.0)          # already expired
    assert a.on_command(slot(1.0, 5), 1.0)
    assert not a.on_command(slot(0.9, 4), 1.0)          # older
    assert a.rejected_commands == 3


def test_estop_latches_and_pauses_the_automaton():
    a = Agent(CFG)
    a.on_heartbeat(hb(0.0), 0.0)
    a.on_command(slot(0.0, 1), 0.0)
    a.on_group(GroupCommand(stamp_s=0.0, seq=1, estop=True), 0.0)
    out = a.step(0.04, odo(0.04))
    assert out.velocity.v_mps == 0.0 and out.state.halt is HaltReason.ESTOP
    assert out.state.automaton is RobotAutomatonState.STATIONARY
    a.on_command(slot(0.05, 2), 0.05)
    assert a.step(0.08, odo(0.08)).state.halt is HaltReason.ESTOP   # still latched
    a.on_group(GroupCommand(stamp_s=0.1, seq=2, estop=False), 0.1)
    a.on_heartbeat(hb(0.1), 0.1)
    assert a.step(0.12, odo(0.12)).state.halt is HaltReason.NONE


def test_at_slot_is_reported():
    a = Agent(CFG)
    a.on_heartbeat(hb(0.0), 0.0)
    a.on_command(slot(0.0, 1, x=0.1, mode=AutomatonInput.MOVEMENT), 0.0)
    out = a.step(0.04, odo(0.04))
    assert out.state.at_slot and out.state.automaton is RobotAutomatonState.FORMATION


def test_a_still_slot_is_reached_only_facing_its_heading():
    a = Agent(CFG)
    a.on_heartbeat(hb(0.0), 0.0)
    cmd = SlotCommand(stamp_s=0.0, deadline_s=0.5, seq=1, robot_id="r2", mode=AutomatonInput.TRANSFORM,
                      target=Pose2D(x_m=0.05, y_m=0.0, yaw_rad=1.0))
    a.on_command(cmd, 0.0)
    out = a.step(0.04, odo(0.04))
    assert not out.state.at_slot                       # in place, but facing 1 rad off
    assert abs(out.velocity.v_mps) <= 0.1 and out.velocity.omega_radps > 0.0   # turns, only creeping


def test_a_restarted_station_can_release_the_estop():
    a = Agent(CFG)
    a.on_heartbeat(hb(5.0, epoch=11), 5.0)
    a.on_group(GroupCommand(stamp_s=5.0, seq=7, epoch=11, estop=True), 5.0)
    a.on_group(GroupCommand(stamp_s=4.0, seq=8, epoch=11, estop=False), 5.0)   # older: ignored
    assert a.step(5.0, odo(5.0)).state.halt is HaltReason.ESTOP
    a.on_heartbeat(hb(9.0, epoch=12), 9.0)                                     # the new session
    a.on_group(GroupCommand(stamp_s=9.0, seq=0, epoch=12, estop=False), 9.0)   # its seq from 0
    assert a.step(9.0, odo(9.0)).state.halt is not HaltReason.ESTOP


def test_an_agent_follows_the_session_of_the_heartbeat_and_refuses_the_others():
    """Issue 13 part 2: the station's epoch comes with its heartbeat (only the station may send one
    on a secured bus); a bigger seq or a newer stamp of another session does not get in."""
    a = Agent(CFG)
    assert not a.on_command(slot(0.0, 1), 0.0)                 # no session followed yet
    a.on_heartbeat(hb(0.0, epoch=7), 0.0)
    assert a.on_command(slot(0.0, 1).model_copy(update={"epoch": 7}), 0.0)
    assert not a.on_command(slot(0.1, 2 ** 40).model_copy(update={"epoch": 8}), 0.1)   # another session's
    assert a.other_epoch_refused == 2
    # a release from another session is refused; an e-stop from any is taken
    a.on_group(GroupCommand(stamp_s=0.2, seq=1, epoch=8, estop=True), 0.2)
    assert a.step(0.2, odo(0.2)).state.halt is HaltReason.ESTOP
    a.on_group(GroupCommand(stamp_s=0.3, seq=2, epoch=8, estop=False), 0.3)
    assert a.step(0.3, odo(0.3)).state.halt is HaltReason.ESTOP
    a.on_group(GroupCommand(stamp_s=0.4, seq=2, epoch=7, estop=False), 0.4)
    assert a.step(0.4, odo(0.4)).state.halt is not HaltReason.ESTOP
    # the station restarts: the new session's seq 1 is taken, the old session's next refused
    a.on_heartbeat(hb(0.5, epoch=9), 0.5)
    assert a.on_command(slot(0.5, 1).model_copy(update={"epoch": 9}), 0.5) and a.epochs_followed == 2
    assert not a.on_command(slot(0.55, 99).model_copy(update={"epoch": 7}), 0.55)


def _state(rid, t, x, y):
    from agents.wire.messages import RobotRole, RobotState
    return RobotState(stamp_s=t, robot_id=rid, role=RobotRole.FOLLOWER, pose=Pose2D(x_m=x, y_m=y, yaw_rad=0.0),
                      v_mps=0.0, omega_radps=0.0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.01,
                      automaton=RobotAutomatonState.FORMATION)


def test_a_keep_law_hears_near_fresh_peers_and_is_pushed_away_from_them():
    from agents.config import ControlConfig

    cfg = AgentConfig(robot_id="r2", control=ControlConfig(track="tactical_keep", neighbour_range_m=3.0,
                                                           neighbour_timeout_s=0.5))
    assert Agent(cfg).listens_to_peers and not Agent(CFG).listens_to_peers

    def forward_speed(peers):
        a = Agent(cfg)
        a.on_heartbeat(hb(0.0), 0.0)
        a.on_command(slot(0.0, 1, x=1.0, mode=AutomatonInput.MOVEMENT), 0.0)   # its slot 1 m ahead
        for rid, x in peers:
            a.on_peer_state(_state(rid, 0.0, x, 0.0), 0.0)
        out = a.step(0.04, odo(0.04))
        return out.velocity.v_mps, out.state.neighbours

    alone, heard = forward_speed([])
    assert heard == 0 and alone == pytest.approx(0.6)        # k_eps * 1 m
    # a neighbour 0.5 m ahead (inside d = 1 m) holds it back; one 10 m away and its own report do not count
    pushed, heard = forward_speed([("r3", 0.5), ("r4", 10.0), ("r2", 0.1)])
    assert heard == 1 and pushed == pytest.approx(0.6 - 1.0 * (1.0 - 0.5) / 0.5 * 0.5)


def test_a_peer_that_went_quiet_is_forgotten():
    from agents.config import ControlConfig

    a = Agent(AgentConfig(robot_id="r2", control=ControlConfig(track="tactical_keep", neighbour_timeout_s=0.5)))
    a.on_peer_state(_state("r3", 0.0, 0.5, 0.0), 0.0)
    assert len(a.neighbours(a.fusion.estimate.pose, 0.4)) == 1
    assert a.neighbours(a.fusion.estimate.pose, 0.6) == ()


def test_a_law_without_neighbours_ignores_peer_reports():
    a = Agent(CFG)
    a.on_peer_state(_state("r3", 0.0, 0.5, 0.0), 0.0)
    a.on_heartbeat(hb(0.0), 0.0)
    a.on_command(slot(0.0, 1), 0.0)
    assert a.step(0.04, odo(0.04)).state.neighbours == 0


def test_the_dynamic_window_aims_where_the_moving_slot_will_be(monkeypatch):
    """The dynamic window is given the slot where it will be at the end of its arcs (the slot's
    speed times the horizon ahead, along its heading), not where it is now."""
    import math

    import agents.agent.agent as agent_module
    from agents.wire.messages import LidarScan

    seen = []
    real = agent_module.dwa_choose
    monkeypatch.setattr(agent_module, "dwa_choose", lambda *a: seen.append(a[2]) or real(*a))
    a = Agent(AgentConfig(robot_id="r2", control={"local_planner": "dwa"}))
    a.on_heartbeat(hb(0.0), 0.0)
    a.on_command(SlotCommand(stamp_s=0.0, deadline_s=0.5, seq=1, robot_id="r2", mode=AutomatonInput.MOVEMENT,
                             target=Pose2D(x_m=1.0, y_m=0.0, yaw_rad=math.pi / 2), v_ref_mps=0.5), 0.0)
    scan = LidarScan(stamp_s=0.0, robot_id="r2", angle_min_rad=-math.pi, angle_increment_rad=math.pi / 90,
                     range_max_m=8.0, ranges_m=(math.inf,) * 180)
    a.step(0.04, SensorReadings(odometry=odo(0.04).odometry, scan=scan))
    horizon = CFG.control.dwa.horizon_s
    assert seen and seen[-1] == pytest.approx((1.0, 0.5 * horizon), abs=0.02)   # robot frame: x ahead, y left


def test_a_forwarded_scan_carries_the_last_gps_fix_once():
    import math

    from agents.wire.messages import GpsFix, LidarScan

    a = Agent(CFG)
    scan = LidarScan(stamp_s=0.0, robot_id="r2", angle_min_rad=0.0, angle_increment_rad=math.radians(1),
                     range_max_m=8.0, ranges_m=(math.inf,) * 10)
    fixes = [GpsFix(stamp_s=0.1 * k, robot_id="r2", x_m=0.1 * k, y_m=0.0, std_m=0.5) for k in (1, 2)]
    first = a.step(0.2, SensorReadings(odometry=odo(0.2).odometry, gps=fixes, scan=scan)).scan_to_forward
    again = a.step(0.3, SensorReadings(odometry=odo(0.3).odometry, scan=scan)).scan_to_forward
    assert first.gnss is not None and (first.gnss.stamp_s, first.gnss.x_m, first.gnss.std_m) == (0.2, 0.2, 0.5)
    assert first.odom is not None and again.gnss is None          # each fix goes to the station once


def test_a_forged_future_command_is_refused_and_locks_nobody_out():
    """Issue 13's attack: a SlotCommand with seq 2**62 and a stamp far in the future had locked the
    robot out of the station's commands.  Stamped beyond the allowed skew, or expiring beyond the
    allowed TTL, it is refused and counted; the station's next command is taken."""
    a = Agent(CFG)
    a.on_heartbeat(hb(10.0), 10.0)
    forged = SlotCommand(stamp_s=1e6, deadline_s=1e6 + 0.5, seq=2 ** 62, robot_id="r2",
                         mode=AutomatonInput.MOVEMENT, target=Pose2D(x_m=50.0, y_m=0.0, yaw_rad=0.0))
    long_lived = SlotCommand(stamp_s=10.0, deadline_s=10.0 + 3600.0, seq=2 ** 62, robot_id="r2",
                             mode=AutomatonInput.MOVEMENT, target=Pose2D(x_m=50.0, y_m=0.0, yaw_rad=0.0))
    assert not a.on_command(forged, 10.0) and not a.on_command(long_lived, 10.0)
    assert a.future_stamps_refused == 2 and a.rejected_commands == 2
    assert a.on_command(slot(10.04, seq=5), 10.05)                  # the station's own, a little ahead: fine
    assert a.on_command(slot(10.1, seq=6), 10.1)


def test_a_forged_future_release_cannot_outrank_the_station():
    """A release stamped far ahead is refused; an e-stop stamped far ahead is taken as of now, so
    the station's next release still works."""
    a = Agent(CFG)
    a.on_heartbeat(hb(1.0), 1.0)
    a.on_group(GroupCommand(stamp_s=1.0, seq=1, estop=True), 1.0)
    a.on_group(GroupCommand(stamp_s=1e6, seq=2, estop=False), 1.1)          # forged release
    assert a.step(1.2, odo(1.2)).state.halt is HaltReason.ESTOP
    a.on_group(GroupCommand(stamp_s=1e6, seq=3, estop=True), 1.3)           # forged e-stop: taken
    assert a.future_stamps_refused == 2
    a.on_group(GroupCommand(stamp_s=3.0, seq=4, estop=False), 3.0)          # the station's release
    a.on_heartbeat(hb(3.0), 3.0)
    assert a.step(3.02, odo(3.02)).state.halt is not HaltReason.ESTOP


def _moving(v, t):
    return SensorReadings(odometry=[Odometry(stamp_s=t, robot_id="r2", x_m=0.0, y_m=0.0, yaw_rad=0.0,
                                             v_mps=v, omega_radps=0.0)])


def test_the_station_may_be_silent_for_less_the_faster_the_robot_goes():
    """Issue 13 part 7: at rest within watchdog.standstill_s of the last heartbeat, so the braking
    time at the present speed and two loop periods come off the silence allowed."""
    wd, lim = CFG.watchdog, CFG.limits
    for v in (0.0, 0.5, 1.0):
        a = Agent(CFG)
        a.on_heartbeat(hb(0.0), 0.0)
        a.on_command(slot(0.0, 1), 0.0)
        a.step(0.0, _moving(v, 0.0))
        silent = min(wd.timeout_s, wd.standstill_s - v / lim.brake_mps2 - 2 / CFG.loop_hz)
        assert a.station_timeout_s() == pytest.approx(silent)
        assert a.step(silent - 0.005, _moving(v, silent - 0.005)).state.halt is HaltReason.NONE
        out = a.step(silent + 0.005, _moving(v, silent + 0.005))
        assert out.state.halt is HaltReason.STATION_LOST and out.velocity.v_mps == 0.0 and out.velocity.brake
        # and the budget holds: silence, then braking from v at brake_mps2, inside standstill_s
        assert silent + 2 / CFG.loop_hz + v / lim.brake_mps2 <= wd.standstill_s + 1e-9


def test_a_config_that_cannot_stop_in_time_is_refused_naming_the_keys():
    with pytest.raises(ValueError, match="watchdog.standstill_s.*limits.brake_mps2"):
        AgentConfig(limits={"v_max_mps": 2.0})


def test_after_a_long_loss_the_robot_holds_until_the_operators_release():
    """Issue 13 part 6: a station frozen for longer than latch_after_s does not set the robot going
    when it comes back; the next release made after the loss does (a repeat of an older one does not)."""
    a = Agent(CFG)
    a.on_group(GroupCommand(stamp_s=0.0, seq=0, estop=False, released_at_s=0.0), 0.0)
    a.on_heartbeat(hb(0.0), 0.0)
    a.on_command(slot(0.0, 1), 0.0)
    assert a.step(0.04, odo(0.04)).state.halt is HaltReason.NONE
    # a short loss: halted while silent, moving again by itself when the station is back
    assert a.step(0.6, odo(0.6)).state.halt is HaltReason.STATION_LOST
    a.on_heartbeat(hb(0.7), 0.7)
    a.on_command(slot(0.7, 2), 0.7)
    assert a.step(0.72, odo(0.72)).state.halt is HaltReason.NONE
    # a long loss (3 s): held once the station is back, through its commands and repeats
    assert a.step(2.0, odo(2.0)).state.halt is HaltReason.STATION_LOST and a.awaiting_release
    a.on_heartbeat(hb(3.7), 3.7)
    a.on_command(slot(3.7, 3), 3.7)
    a.on_group(GroupCommand(stamp_s=3.7, seq=0, estop=False, released_at_s=0.0), 3.7)   # the old release, repeated
    out = a.step(3.72, odo(3.72))
    assert out.state.halt is HaltReason.AWAIT_RELEASE and out.velocity.v_mps == 0.0
    # a release claiming a time after its own stamp is not believed
    a.on_group(GroupCommand(stamp_s=3.8, seq=0, estop=False, released_at_s=3.9), 3.8)
    assert a.awaiting_release
    a.on_group(GroupCommand(stamp_s=4.0, seq=0, estop=False, released_at_s=4.0), 4.0)   # the operator's resume
    a.on_heartbeat(hb(4.0), 4.0)
    a.on_command(slot(4.0, 4), 4.0)
    assert a.step(4.02, odo(4.02)).state.halt is HaltReason.NONE


def test_a_restarted_simulator_forgets_the_old_time_and_holds_until_released():
    a = Agent(CFG)
    a.on_heartbeat(hb(500.0), 500.0)
    a.on_command(slot(500.0, 9, ttl=0.5), 500.0)
    a.on_group(GroupCommand(stamp_s=500.0, seq=1, estop=False, released_at_s=100.0), 500.0)
    assert a.step(500.02, odo(500.02)).state.halt is HaltReason.NONE
    a.on_clock_reset(0.04)                            # the old command's deadline (500.5) would still hold
    out = a.step(0.08, odo(0.08))
    assert out.state.halt is HaltReason.STATION_LOST and out.velocity.v_mps == 0.0
    a.on_heartbeat(hb(0.1), 0.1)
    a.on_command(slot(0.1, 1), 0.1)
    a.on_group(GroupCommand(stamp_s=0.1, seq=0, estop=False, released_at_s=0.0), 0.1)   # no release since
    assert a.step(0.12, odo(0.12)).state.halt is HaltReason.AWAIT_RELEASE
    a.on_group(GroupCommand(stamp_s=3.0, seq=1, estop=False, released_at_s=3.0), 3.0)   # the operator's resume
    a.on_heartbeat(hb(3.0), 3.0)
    a.on_command(slot(3.0, 2), 3.0)
    assert a.step(3.02, odo(3.02)).state.halt is HaltReason.NONE
