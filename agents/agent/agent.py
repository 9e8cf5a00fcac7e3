"""`Agent`: the component that runs on each robot board.  No I/O: runtimes feed it.

Each `step(now, readings)` fuses the sensors (S11), checks the watchdog, applies the
latest station command to the robot automaton (S13), runs the control law the automaton
selects and returns the velocity for the driver and the state to publish.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from agents.logic.automaton import ControlLaw, RobotAutomaton, RobotInput, RobotMode
from agents.config import AgentConfig
from agents.control import MotionLimits, SlotReference, make_controller, uses_neighbours
from agents.control.dwa import choose as dwa_choose
from agents.control.dwa import scan_points
from agents.control.tracking import tracking_errors
from agents.agent.readings import SensorReadings
from agents.geometry import Pose, wrap_angle
from agents.localisation.ekf import PoseEkf
from agents.localisation.fusion import PoseFusion
from agents.logic.watchdog import HaltReason as Halt
from agents.logic.watchdog import LinkTimes, halt_reason, link_timeout_s, stop_time_s
from agents.wire.messages import (
    AutomatonInput,
    CameraFix,
    GnssPosition,
    GroupCommand,
    HaltReason,
    RobotAutomatonState,
    LidarScan,
    Pose2D,
    RejoinRequest,
    RobotState,
    SlamFix,
    SlotCommand,
    StationHeartbeat,
    VelocityCommand,
)


SCAN_STALE_S = 0.5   # an older scan is not used by the local planner
# The logic's alphabets and the wire's name the same members (by value): the agent maps them.
_INPUT_OF = {u: RobotInput(u.value) for u in AutomatonInput}
_WIRE_MODE = {x: RobotAutomatonState(x.value) for x in RobotMode}
_WIRE_HALT = {h: HaltReason(h.value) for h in Halt}


@dataclass(frozen=True)
class AgentOutput:
    velocity: VelocityCommand
    state: RobotState
    scan_to_forward: LidarScan | None = None


class Agent:
    def __init__(self, cfg: AgentConfig):
        self.cfg = cfg
        self.fusion = self._new_fusion()
        self._dwa = cfg.control.dwa.params()
        self.automaton = RobotAutomaton()
        self._track = make_controller(cfg.control.track, **cfg.control.track_gains)
        self._reform = make_controller(cfg.control.reform, **cfg.control.reform_gains)
        self._limits = MotionLimits(cfg.limits.v_max_mps, cfg.limits.omega_max_radps)
        self._command: SlotCommand | None = None
        self._command_at: float | None = None
        self._heartbeat_at: float | None = None
        self._odometry_at: float | None = None
        self._odom: Pose2D | None = None          # the last odometry reading's pose
        self._estop = False
        self._group_stamp = -math.inf
        # After a loss longer than watchdog.latch_after_s: the last heartbeat's arrival before it;
        # the robot is held until a release made later than that (None: not latched).
        self._lost_since: float | None = None
        self.rejected_commands = 0
        self.future_stamps_refused = 0     # commands and group commands stamped or expiring too far ahead
        self._epoch: int | None = None     # the station session followed: its heartbeat's epoch
        self.epochs_followed = 0           # sessions followed so far (a restarted station adds one)
        self.other_epoch_refused = 0       # commands and releases of another session, refused
        self._v = 0.0
        self._omega = 0.0
        self._scan: LidarScan | None = None
        self._gnss_unsent: GnssPosition | None = None    # the last GPS fix, until a scan carries it
        self.dwa_blocked = 0     # ticks on which the local planner found nothing safe
        # The other robots' last reported positions (world m) and when they arrived (agent clock),
        # kept only when a law reads its neighbours (S14's formation keeping).
        self.listens_to_peers = uses_neighbours(self._track) or uses_neighbours(self._reform)
        self._peers: dict[str, tuple[float, float, float]] = {}
        self._fault = ""                   # the driver's fault at the last step ("" none)
        self._battery: tuple[float | None, float | None] = (None, None)

    # -- inbox: called by the runtime when a message arrives (in the agent's clock) --
    def on_command(self, cmd: SlotCommand, now: float) -> bool:
        """Accept a command for this robot that is newer than the last and not expired, stamped no
        further ahead of this clock than ``max_clock_skew_s`` and expiring within the allowed TTL."""
        if cmd.robot_id != self.cfg.robot_id or now > cmd.deadline_s:
            self.rejected_commands += 1
            return False
        if cmd.epoch != self._epoch:          # another session's (or before any heartbeat)
            self.rejected_commands += 1
            self.other_epoch_refused += 1
            return False
        wd = self.cfg.watchdog
        if cmd.stamp_s > now + wd.max_clock_skew_s or cmd.deadline_s > now + wd.max_clock_skew_s + wd.max_command_ttl_s:
            self.rejected_commands += 1
            self.future_stamps_refused += 1
            return False
        if self._command is not None and cmd.seq <= self._command.seq and cmd.stamp_s <= self._command.stamp_s:
            self.rejected_commands += 1
            return False
        self._command, self._command_at = cmd, now
        return True

    def on_peer_state(self, state: RobotState, now: float) -> None:
        """Another robot's report: where it is, for the laws that keep clear of neighbours."""
        if self.listens_to_peers and state.robot_id != self.cfg.robot_id:
            self._peers[state.robot_id] = (state.pose.x_m, state.pose.y_m, now)

    def neighbours(self, pose: Pose, now: float) -> tuple[tuple[float, float], ...]:
        """Peers reported within ``neighbour_timeout_s`` and within ``neighbour_range_m`` of ``pose``."""
        ctl = self.cfg.control
        for rid in [r for r, (_, _, at) in self._peers.items() if now - at > ctl.neighbour_timeout_s]:
            del self._peers[rid]
        return tuple((x, y) for x, y, _ in self._peers.values() if pose.distance_to(x, y) <= ctl.neighbour_range_m)

    def on_heartbeat(self, hb: StationHeartbeat, now: float) -> None:
        """The station is alive.  A heartbeat of a new epoch (a restarted station) makes that session
        the one followed: its commands are taken from seq 0, the old session's refused."""
        if hb.epoch != self._epoch:
            self._epoch = hb.epoch
            self._command = None
            self.epochs_followed += 1
        self._heartbeat_at = now

    def on_camera_fix(self, fix: CameraFix) -> bool:
        """The robot seen from above (S11's camera measurement); fused against the pose at the frame's time."""
        if fix.robot_id != self.cfg.robot_id:
            return False
        return self.fusion.on_camera_fix(fix.stamp_s, fix.x_m, fix.y_m, fix.std_m, fix.yaw_rad, fix.yaw_std_rad)

    def on_slam_fix(self, fix: SlamFix) -> bool:
        """The leader's pose from the station's lidar SLAM (S4); fused against the pose at the scan's time."""
        if fix.robot_id != self.cfg.robot_id:
            return False
        return self.fusion.on_slam_fix(fix.stamp_s, fix.x_m, fix.y_m, fix.std_m, fix.yaw_rad, fix.yaw_std_rad)

    def on_rejoin(self, req: RejoinRequest) -> bool:
        """The operator asks this robot back after a driver fault: taken only from the session
        followed, and only while the robot is held (it never moves on a rejoin by itself: the
        station's next commands do that)."""
        return req.robot_id == self.cfg.robot_id and self._epoch is not None and req.epoch == self._epoch

    def on_group(self, cmd: GroupCommand, now: float) -> None:
        """An e-stop is always taken (from any session); a release only from the session followed,
        and when newer than the last group command.

        Ordered by stamp, not seq, so that a restarted station (whose seq starts again at 0)
        can still release the latch it finds.  A stamp further ahead of this clock than
        ``max_clock_skew_s`` is not believed: a release so stamped is refused, and an e-stop so
        stamped is taken as of now, so that neither can outrank the station's next release."""
        ahead = now + self.cfg.watchdog.max_clock_skew_s
        if cmd.stamp_s > ahead:
            self.future_stamps_refused += 1
            if not cmd.estop:
                return
        if not cmd.estop and cmd.epoch != self._epoch:     # a release only from the session followed
            self.other_epoch_refused += 1
            return
        stamp = min(cmd.stamp_s, ahead)
        if cmd.estop or stamp > self._group_stamp:
            self._group_stamp = max(stamp, self._group_stamp)
            self._estop = cmd.estop
        # The operator's release after the loss (never one stamped after the command carrying it).
        if (not cmd.estop and self._lost_since is not None
                and self._lost_since < cmd.released_at_s <= min(cmd.stamp_s, ahead)):
            self._lost_since = None

    @property
    def awaiting_release(self) -> bool:
        """Held after a long loss of the station until the operator releases the group again."""
        return self._lost_since is not None

    def station_timeout_s(self) -> float:
        """How long the heartbeat may be missing at the present speed (see `link_timeout_s`)."""
        lim, wd = self.cfg.limits, self.cfg.watchdog
        stop = stop_time_s(self._v, self._omega, lim.brake_mps2, lim.brake_alpha_radps2)
        return link_timeout_s(wd.standstill_s, stop, 1.0 / self.cfg.loop_hz, wd.timeout_s)

    def on_clock_reset(self, now: float) -> None:
        """The simulator restarted (its clock is back at ``now``, its robots at their start poses):
        forget what was heard in the old time (an old command would stay valid for as long as the
        old run lasted), start the localisation again at the initial pose, and hold the robot until
        the operator releases the group again (a release made after ``now``)."""
        self._heartbeat_at = self._command_at = self._odometry_at = None
        self._command = None
        self._group_stamp = -math.inf
        self._lost_since = now
        self._peers.clear()
        self._odom, self._scan, self._gnss_unsent = None, None, None
        self.fusion = self._new_fusion()

    def _new_fusion(self):
        """The configured localisation filter (S11's or the EKF), at the initial pose."""
        p, params = self.cfg.initial_pose, self.cfg.fusion.params()
        estimator = PoseEkf if params.estimator == "ekf" else PoseFusion
        return estimator(Pose(p.x_m, p.y_m, p.yaw_rad), params)

    # -- the loop --
    def step(self, now: float, readings: SensorReadings, dropped: int = 0) -> AgentOutput:
        for odo in readings.odometry:
            self.fusion.on_odometry(odo.x_m, odo.y_m, odo.yaw_rad, odo.stamp_s)
            self._odometry_at = now
        for fix in readings.gps:
            self.fusion.on_position_fix(fix.x_m, fix.y_m, fix.std_m)
            self._gnss_unsent = GnssPosition(stamp_s=fix.stamp_s, x_m=fix.x_m, y_m=fix.y_m, std_m=fix.std_m)
        if readings.odometry:
            last = readings.odometry[-1]
            self._v, self._omega = last.v_mps, last.omega_radps
            self._odom = Pose2D(x_m=last.x_m, y_m=last.y_m, yaw_rad=last.yaw_rad)
        if readings.scan is not None:
            self._scan = readings.scan
        self._fault = (readings.fault or "")[:200]
        if readings.battery_v is not None:
            self._battery = (readings.battery_v, readings.battery_pct)

        cmd = self._command
        wd = self.cfg.watchdog
        if (self._lost_since is None and self._heartbeat_at is not None
                and now - self._heartbeat_at > wd.latch_after_s):
            self._lost_since = self._heartbeat_at
        halt = halt_reason(
            now,
            LinkTimes(self._heartbeat_at, self._command_at, cmd.deadline_s if cmd else None, self._odometry_at),
            self._estop, wd.timeout_s, wd.sensor_timeout_s, self.awaiting_release, self.station_timeout_s(),
        )
        if self._fault and halt is not Halt.ESTOP:      # the driver says the robot cannot be driven
            halt = Halt.DRIVER_FAULT
        if halt is Halt.ESTOP:
            self.automaton.apply_pause()
        elif cmd is not None and halt is Halt.NONE:
            self.automaton.apply(_INPUT_OF[cmd.mode])

        est = self.fusion.estimate
        pose = est.pose
        v = omega = 0.0
        at_slot = False
        if cmd is not None:
            at_slot = self._at_slot(pose, cmd)
        law = self.automaton.law
        near = self.neighbours(pose, now) if self.listens_to_peers else ()
        if halt is Halt.NONE and cmd is not None and law is not ControlLaw.HOLD:
            yaw = cmd.target.yaw_rad
            # The group's velocity (S14's V) at this slot: the slot's own, along its heading.
            group_velocity = (cmd.v_ref_mps * math.cos(yaw), cmd.v_ref_mps * math.sin(yaw))
            ref = SlotReference(Pose(cmd.target.x_m, cmd.target.y_m, yaw), cmd.v_ref_mps, cmd.omega_ref_radps,
                                group_velocity, near)
            limits = MotionLimits(min(self._limits.v_max_mps, cmd.speed_limit_mps), self._limits.omega_max_radps)
            controller = self._track if law is ControlLaw.TRACK else self._reform
            v, omega = controller.compute(pose, ref, limits)
            if self.cfg.control.local_planner == "dwa":
                v, omega = self._local_plan(now, pose, ref, (v, omega), limits)

        velocity = VelocityCommand(stamp_s=now, deadline_s=now + wd.timeout_s, robot_id=self.cfg.robot_id,
                                   v_mps=v, omega_radps=omega, brake=halt is not Halt.NONE)
        state = RobotState(
            stamp_s=now, robot_id=self.cfg.robot_id, role=self.cfg.role,
            pose=Pose2D(x_m=pose.x, y_m=pose.y, yaw_rad=pose.yaw),
            v_mps=self._v, omega_radps=self._omega,
            var_x_m2=est.var_xy_m2, var_y_m2=est.var_xy_m2, var_yaw_rad2=est.var_yaw_rad2,
            automaton=_WIRE_MODE[self.automaton.state], at_slot=at_slot, halt=_WIRE_HALT[halt],
            cmd_v_mps=v, cmd_omega_radps=omega,
            last_cmd_seq=cmd.seq if cmd else -1,
            dropped_messages=dropped + self.rejected_commands,
            marker_id=self.cfg.marker_id, camera_fixes=self.fusion.camera_fixes,
            camera_fixes_refused=self.fusion.camera_refused, slam_fixes=self.fusion.slam_fixes,
            slam_fixes_refused=self.fusion.slam_refused, neighbours=len(near),
            fault=self._fault, battery_v=self._battery[0], battery_pct=self._battery[1], driver=self.cfg.driver.name,
        )
        forward = None
        if readings.scan is not None:
            # The station's SLAM takes the odometry's increments; its map, the pose it was taken at.
            forward = readings.scan.model_copy(update={"pose": state.pose, "odom": self._odom,
                                                       "gnss": self._gnss_unsent})
            self._gnss_unsent = None
        return AgentOutput(velocity, state, forward)

    def _local_plan(self, now: float, pose: Pose, ref: SlotReference, desired: tuple[float, float],
                    limits: MotionLimits) -> tuple[float, float]:
        """S7: the dynamic window over the latest scan (if fresh), from the measured velocity."""
        scan = self._scan
        if scan is None or now - scan.stamp_s > SCAN_STALE_S:
            return desired
        returns = scan_points(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges_m, scan.range_max_m)
        # Aimed at where the slot will be at the end of the window's arcs, not where it is now:
        # aimed at a moving slot's present place, the arcs at the slot's own speed end past it and
        # score low, and the robot settled about 1 m behind its slot (rock_field's wings).
        ahead = ref.v_ref_mps * self._dwa.horizon_s
        yaw = ref.pose.yaw
        e_x, e_y, _ = tracking_errors(pose, Pose(ref.pose.x + ahead * math.cos(yaw), ref.pose.y + ahead * math.sin(yaw), yaw))
        choice = dwa_choose(desired, (self._v, self._omega), (e_x, e_y), returns, (limits.v_min_mps, limits.v_max_mps),
                            limits.omega_max_radps, self._dwa)
        self.dwa_blocked += choice.blocked
        return choice.v, choice.omega

    def _at_slot(self, pose: Pose, cmd: SlotCommand) -> bool:
        ctl = self.cfg.control
        if pose.distance_to(cmd.target.x_m, cmd.target.y_m) > ctl.slot_tolerance_m:
            return False
        still = abs(cmd.v_ref_mps) < 0.02 and abs(cmd.omega_ref_radps) < 0.02
        return not still or abs(wrap_angle(cmd.target.yaw_rad - pose.yaw)) <= ctl.slot_yaw_tolerance_rad
