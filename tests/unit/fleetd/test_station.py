import math

import numpy as np
import pytest

from agents.wire.messages import AutomatonInput, Pose2D, RobotRole, RobotState
from agents.wire.messages import RobotAutomatonState as RA
from fleetd.config import StationConfig
from fleetd.coordinator import CoordinatorState as CS
from fleetd.formation.wedge import wedge_offsets
from fleetd.mapping.world_map import GoalRejected
from fleetd.station import CommandRefused, Station
from fleetd.station.events import CoordinatorTransition, FormationChosen, GoalReached, OperatorCommand, RoutePlanned

CFG = StationConfig.model_validate({
    "map": {"bounds_m": [-20, -20, 40, 20], "obstacles": [{"name": "rock", "polygon_m": [[10, 5], [12, 5], [12, 7]]}]},
    "mission": {"spacing_m": 2.0, "leader_speed_mps": 0.5},
})


def state(rid, x, y, yaw=0.0, role=RobotRole.FOLLOWER, automaton=RA.STATIONARY, at_slot=False, v=0.0, t=0.0):
    return RobotState(stamp_s=t, robot_id=rid, role=role, pose=Pose2D(x_m=x, y_m=y, yaw_rad=yaw), v_mps=v,
                      omega_radps=0.0, var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.001, automaton=automaton,
                      at_slot=at_slot)


def station_with_fleet(n_followers=3, cfg=CFG):
    st = Station(cfg)
    st.on_presence("r1", True, 0.0)
    st.on_robot_state(state("r1", 0, 0, role=RobotRole.LEADER), 0.0)
    for k in range(n_followers):
        rid = f"r{k + 2}"
        st.on_presence(rid, True, 0.0)
        st.on_robot_state(state(rid, -2.0 * (k + 1), 0), 0.0)
    return st


def test_goals_are_validated_and_name_the_bad_point():
    st = station_with_fleet()
    with pytest.raises(GoalRejected) as err:
        st.set_goals([(5, 0), (11.5, 5.5)])
    assert err.value.index == 1 and "rock" in str(err.value)
    assert st.mission.goals == []
    with pytest.raises(GoalRejected, match="outside"):
        st.set_goals([(100, 0)])
    with pytest.raises(GoalRejected, match="finite"):
        st.set_goals([(math.nan, 0)])


def test_start_needs_goals_and_a_leader():
    st = Station(CFG)
    st.set_goals([(5, 0)])
    with pytest.raises(CommandRefused, match="no leader"):
        st.start(0.0)
    st = station_with_fleet()
    with pytest.raises(CommandRefused, match="no goals"):
        st.start(0.0)


def test_commands_refused_by_state_name_the_state():
    st = station_with_fleet()
    with pytest.raises(CommandRefused) as err:
        st.pause(0.0)
    assert err.value.state is CS.INITIAL and "initial" in str(err.value)
    with pytest.raises(CommandRefused, match="only a paused mission"):
        st.resume(0.0)
    st.set_goals([(10, 0)])
    st.start(0.0)
    with pytest.raises(CommandRefused, match="already under way"):
        st.start(0.1)


def test_every_command_has_a_deadline_and_the_state_output():
    st = station_with_fleet()
    out = st.step(1.0)
    assert {c.robot_id for c in out.commands} == {"r1", "r2", "r3", "r4"}
    assert all(c.deadline_s == pytest.approx(1.0 + CFG.safety.command_ttl_s) for c in out.commands)
    assert all(c.mode is AutomatonInput.PAUSE for c in out.commands)
    assert out.heartbeat is not None and out.heartbeat.coordinator_state == "initial"
    seqs = [c.seq for c in out.commands] + [c.seq for c in st.step(1.05).commands]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)


def test_offline_robots_get_no_commands():
    st = station_with_fleet()
    st.on_presence("r3", False, 1.0)
    assert {c.robot_id for c in st.step(1.0).commands} == {"r1", "r2", "r4"}


def test_reform_then_keep_formation_then_success():
    # "direct": the re-form's targets are the final slots (guarded sends points on the way: below)
    st = station_with_fleet(cfg=CFG.model_copy(update={"mission": CFG.mission.model_copy(update={"reform_mode": "direct"})}))
    st.set_goals([(10, 0), (20, 0)])
    st.start(0.0)
    out = st.step(0.1)
    assert st.coordinator.state is CS.REFORM
    targets = {c.robot_id: c.target for c in out.commands}
    assert all(c.mode is AutomatonInput.TRANSFORM for c in out.commands)
    for rid, (dx, dy) in zip(["r2", "r3", "r4"], wedge_offsets(3, 2.0)):
        assert (targets[rid].x_m, targets[rid].y_m) == pytest.approx((dx, dy))
    # Everyone reports at its slot -> success_p -> keep formation.
    for rid, t in targets.items():
        role = RobotRole.LEADER if rid == "r1" else RobotRole.FOLLOWER
        st.on_robot_state(state(rid, t.x_m, t.y_m, role=role, automaton=RA.REFORMING, at_slot=True, t=0.2), 0.2)
    st.step(0.2)
    assert st.coordinator.state is CS.KEEP_FORMATION
    out = st.step(0.25)
    leader_cmd = next(c for c in out.commands if c.robot_id == "r1")
    assert (leader_cmd.target.x_m, leader_cmd.target.y_m) == (10, 0)
    assert all(c.mode is AutomatonInput.MOVEMENT for c in out.commands)
    # The leader reaches goal 1 -> heads for goal 2.
    st.on_robot_state(state("r1", 9.9, 0.1, role=RobotRole.LEADER, automaton=RA.FORMATION, v=0.5, t=0.3), 0.3)
    out = st.step(0.3)
    assert st.mission.index == 1
    leader_cmd = next(c for c in out.commands if c.robot_id == "r1")
    assert (leader_cmd.target.x_m, leader_cmd.target.y_m) == (20, 0)
    # At the last goal with everyone at its slot and the leader still -> success_m -> initial.
    st.on_robot_state(state("r1", 20.0, 0.0, role=RobotRole.LEADER, automaton=RA.FORMATION, t=0.4), 0.4)
    for rid in ("r2", "r3", "r4"):
        st.on_robot_state(state(rid, 0, 0, automaton=RA.FORMATION, at_slot=True, t=0.4), 0.4)
    st.step(0.4)
    assert st.coordinator.state is CS.INITIAL
    assert st.mission.remaining == 0
    assert [e.event.input for e in st.events.of(CoordinatorTransition)] == ["movement", "success_p", "success_m"]


def test_the_leader_waits_for_lagging_followers():
    st = station_with_fleet(1)
    st.set_goals([(10, 0)])
    st.start(0.0)
    st.step(0.05)
    st.on_robot_state(state("r1", 0, 0, role=RobotRole.LEADER, automaton=RA.REFORMING, at_slot=True), 0.1)
    st.on_robot_state(state("r2", -1.41, 1.41, automaton=RA.REFORMING, at_slot=True), 0.1)
    st.step(0.1)
    assert st.coordinator.state is CS.KEEP_FORMATION
    lead = lambda out: next(c for c in out.commands if c.robot_id == "r1")
    assert lead(st.step(0.15)).speed_limit_mps == pytest.approx(0.5)
    st.on_robot_state(state("r2", -8.0, 0.0, automaton=RA.FORMATION), 0.2)   # far behind its slot
    assert lead(st.step(0.2)).speed_limit_mps == 0.0


def test_stop_latches_estop_and_start_releases_it():
    st = station_with_fleet()
    st.set_goals([(10, 0)])
    st.start(0.0)
    st.stop(0.5)
    out = st.step(0.5)
    assert st.coordinator.state is CS.INITIAL
    assert out.group is not None and out.group.estop
    assert all(c.mode is AutomatonInput.PAUSE for c in out.commands)
    st.start(1.0)
    out = st.step(1.0)
    assert out.group is not None and not out.group.estop and out.group.seq > 0


@pytest.mark.parametrize("seed", range(20))
def test_no_sequence_of_inputs_moves_a_robot_in_stop_or_initial(seed):
    """Random operator commands and robot reports: in stop/initial every command is pause with a still target."""
    rng = np.random.default_rng(seed)
    st = station_with_fleet()
    st.set_goals([(10, 0), (15, 5)])
    t = 0.0
    for _ in range(300):
        t += 0.05
        op = rng.integers(0, 8)
        try:
            if op == 0:
                st.start(t)
            elif op == 1:
                st.pause(t)
            elif op == 2:
                st.resume(t)
            elif op == 3:
                st.stop(t)
            elif op == 4:
                st.set_goals([(10, 0)])
        except CommandRefused:
            pass
        for rid in ("r1", "r2", "r3", "r4"):
            role = RobotRole.LEADER if rid == "r1" else RobotRole.FOLLOWER
            st.on_robot_state(state(rid, *rng.uniform(-5, 15, 2), role=role, automaton=list(RA)[rng.integers(0, 3)],
                                    at_slot=bool(rng.integers(0, 2)), v=float(rng.uniform(0, 0.5)), t=t), t)
        out = st.step(t)
        if st.coordinator.state in (CS.STOP, CS.INITIAL):
            assert all(c.mode is AutomatonInput.PAUSE and c.v_ref_mps == 0.0 and c.speed_limit_mps == 0.0
                       for c in out.commands)


def test_a_scan_is_dropped_while_a_robot_online_has_not_said_where_it_is():
    """Its returns would be taken for an obstacle: the group's own robots are told apart by their reports."""
    from agents.wire.messages import LidarScan

    cfg = CFG.model_copy(update={"planner": "astar"})
    st = Station(cfg)
    st.on_presence("r1", True, 0.0)
    st.on_robot_state(state("r1", 0, 0, role=RobotRole.LEADER), 0.0)
    st.on_presence("r2", True, 0.0)            # online, no state yet; it stands 3 m ahead of the leader
    # two beams: 3 m ahead (r2) and 4 m to the left (a real obstacle), each seen twice (lidar_min_hits)
    ranges = [math.inf] * 360
    ranges[0], ranges[90] = 2.75, 4.0
    scan = LidarScan(stamp_s=0.1, robot_id="r1", angle_min_rad=0.0, angle_increment_rad=math.radians(1),
                     range_max_m=12.0, ranges_m=tuple(ranges))
    for _ in range(2):
        st.on_scan(scan, 0.1)
    assert st.route.layer.obstacle_cells == 0
    st.on_robot_state(state("r2", 3.0, 0.0), 0.2)
    for _ in range(2):
        st.on_scan(scan, 0.2)
    mask = st.route.layer.lidar_mask()
    rows, cols = np.nonzero(mask)
    g = st.route.layer
    xs, ys = g.x0_m + (cols + 0.5) * g.res_m, g.y0_m + (rows + 0.5) * g.res_m
    assert len(xs) == 1 and (xs[0], ys[0]) == pytest.approx((0.0, 4.0), abs=g.res_m)   # only the obstacle


def form_up(st, t_step, t_report):
    """Step the re-form at ``t_step``; every robot then reports at its final slot (the leader at the
    anchor it holds), and the station moves on."""
    targets = {c.robot_id: (c.target.x_m, c.target.y_m) for c in st.step(t_step).commands}
    targets.update(zip(st.group.reform.ids, map(tuple, st.group.reform.g)))
    for rid, (x, y) in targets.items():
        role = RobotRole.LEADER if rid == "r1" else RobotRole.FOLLOWER
        st.on_robot_state(state(rid, x, y, role=role, automaton=RA.REFORMING, at_slot=True, t=t_report), t_report)
    st.step(t_report)


def test_a_mission_leaves_its_decisions_in_the_event_log_in_order():
    st = station_with_fleet()
    with pytest.raises(CommandRefused):
        st.start(0.0)                                         # no goals yet
    st.set_goals([(10, 0), (20, 0)], now=0.0)
    st.start(0.0)
    form_up(st, 0.1, 0.2)
    st.step(0.25)
    st.on_robot_state(state("r1", 9.9, 0.1, role=RobotRole.LEADER, automaton=RA.FORMATION, v=0.5, t=0.3), 0.3)
    st.step(0.3)
    got = [(e.event.kind, e.stamp_s) for e in st.events.after(0)]
    assert got == [("robot_joined", 0.0)] * 4 + [
        ("operator_command", 0.0),                            # start refused
        ("goals_added", 0.0), ("operator_command", 0.0),
        ("coordinator_transition", 0.0), ("operator_command", 0.0),   # start: initial --movement--> reform
        ("robots_assigned", 0.1),
        ("coordinator_transition", 0.2),                      # success_p
        ("route_planned", 0.25),
        ("goal_reached", 0.3), ("route_planned", 0.3),
    ]
    refused = st.events.after(0, kinds={"operator_command"})[0].event
    assert not refused.accepted and refused.command == "start" and "no goals" in refused.detail
    reached = st.events.of(GoalReached)[0]
    assert reached.stamp_s == 0.3 and reached.event.goal == (10, 0)
    assert [e.event.reason for e in st.events.of(RoutePlanned)] == ["new goal", "new goal"]


def test_the_automatic_choice_is_recorded_with_the_room_it_saw():
    cfg = CFG.model_copy(update={"mission": CFG.mission.model_copy(update={"formation_auto": True})})
    st = Station(cfg)
    st.on_presence("r1", True, 0.0)
    st.on_robot_state(state("r1", 0, 0, role=RobotRole.LEADER), 0.0)
    for k in range(3):
        st.on_presence(f"r{k + 2}", True, 0.0)
        st.on_robot_state(state(f"r{k + 2}", -2.0 * (k + 1), 0), 0.0)
    st.set_formation("column", 0.0)                      # the operator's pick turns the choice off ...
    assert not st.group.auto
    st.set_formation("auto", 0.0)                        # ... and "auto" turns it back on
    commands = [(e.event.command, e.event.detail) for e in st.events.of(OperatorCommand)]
    assert commands == [("formation", "column"), ("formation", "the station chooses the shape")]
    st.group.formation.free_sides_m = None
    st.set_goals([(10, 0)], now=0.0)
    st.start(0.0)
    form_up(st, 0.1, 0.2)
    st.step(0.3)                                          # keeping formation: the choice looks at open ground
    chosen = [e.event for e in st.events.of(FormationChosen)]
    assert chosen[0].by == "operator" and chosen[-1].by == "auto" and chosen[-1].shape == "wedge"
    assert chosen[-1].free_left_m is not None and chosen[-1].free_left_m > 3


def test_robots_held_after_a_lost_station_pause_the_mission_until_the_operator_resumes():
    """Issue 13 part 6: a robot that lost the station for long holds (await_release); the mission
    pauses and says why, and only the operator's resume (a new release time) sets it going."""
    from agents.wire.messages import HaltReason
    from fleetd.station.events import GroupHeld

    st = station_with_fleet()
    st.set_goals([(10, 0)])
    st.start(1.0)
    assert st.step(1.0).group.released_at_s == 1.0
    held = state("r3", -4.0, 0, t=5.0).model_copy(update={"halt": HaltReason.AWAIT_RELEASE})
    st.on_robot_state(held, 5.0)
    st.step(5.0)
    assert st.coordinator.state is CS.STOP
    assert [e.event.robot_ids for e in st.events.of(GroupHeld)] == [("r3",)]
    st.resume(6.0)
    assert st.step(6.0).group.released_at_s == 6.0
    # the robot reports it still holds before the release reached it: no second pause
    st.on_robot_state(held.model_copy(update={"stamp_s": 6.05}), 6.05)
    st.step(6.05)
    assert st.coordinator.state is CS.REFORM and len(st.events.of(GroupHeld)) == 1


def _fleet_station(lidars: tuple[str, ...]):
    cfg = StationConfig.model_validate({
        **CFG.model_dump(), "fleet": {"robots": [{"id": rid, "role": "leader" if rid == "r1" else "follower",
                                                  "lidar": rid in lidars} for rid in ("r1", "r2", "r3", "r4")]}})
    st = Station(cfg)
    for k, rid in enumerate(("r1", "r2", "r3", "r4")):
        st.on_presence(rid, True, 0.0)
        st.on_robot_state(state(rid, -2.0 * k, 0.5 * k), 0.0)
    st.set_goals([(10, 0)])
    st.start(0.0)
    st.step(0.0)
    return st


def test_a_lost_leader_hands_over_to_the_nearest_robot_with_a_lidar():
    """Issue 13 part 9: the leader lost under way; r3 and r4 carry a lidar, r3 is nearer where the
    leader was: it leads, the group re-forms round it, and the old leader back is a follower."""
    from fleetd.station.events import LeaderHandedOver

    st = _fleet_station(lidars=("r1", "r3", "r4"))
    st.on_presence("r1", False, 1.0)
    st.step(1.0)
    assert st.fleet.leader().robot_id == "r3" and st.coordinator.state is CS.REFORM
    assert [(e.event.lost, e.event.leader) for e in st.events.of(LeaderHandedOver)] == [("r1", "r3")]
    out = st.step(1.05)
    assert {c.robot_id for c in out.commands} == {"r2", "r3", "r4"}
    st.on_presence("r1", True, 2.0)
    st.on_robot_state(state("r1", 0.0, 0.0, role=RobotRole.LEADER), 2.0)   # it claims the lead: not believed
    st.step(2.0)
    assert st.fleet.leader().robot_id == "r3" and st.fleet.robots["r1"].role is RobotRole.FOLLOWER


def test_a_lost_leader_with_nobody_to_lead_pauses_the_group_and_says_why():
    from fleetd.station.events import LeaderLost

    st = _fleet_station(lidars=("r1",))
    st.on_presence("r1", False, 1.0)
    st.step(1.0)
    assert st.coordinator.state is CS.STOP and st.fleet.leader() is None
    assert "no robot online has a lidar" in st.events.of(LeaderLost)[0].event.why


def test_a_mission_holds_a_bounded_number_of_goals():
    from fleetd.station.station import MAX_GOALS

    st = station_with_fleet()
    st.set_goals([(1.0 + 0.001 * k, 0.0) for k in range(MAX_GOALS - 1)])
    st.set_goals([(2.0, 0.0)], append=True)
    with pytest.raises(GoalRejected, match="at most 1000 goals"):
        st.set_goals([(3.0, 0.0)], append=True)
    assert len(st.mission.goals) == MAX_GOALS


def test_a_restarted_station_carries_on_from_its_snapshot_held_in_stop():
    """Issue 13 part 6: goals, progress, the shape and the drone map's obstacles come back; a
    mission that was under way is held in stop until the operator resumes."""
    from fleetd.station.events import MissionRestored

    st = station_with_fleet()
    st.set_goals([(10, 0), (20, 0), (30, 5)])
    st.start(0.0)
    st.set_formation("column", 0.5)
    st.mission.advance(1.0)
    st.on_drone_obstacles([np.array([[5.0, 5.0], [6.0, 5.0], [6.0, 6.0]])])
    snap = st.snapshot()
    again = station_with_fleet()
    again.restore(snap, 0.0)
    assert again.mission.goals == [(10, 0), (20, 0), (30, 5)] and again.mission.index == 1
    assert again.formation == "column" and again.coordinator.state is CS.STOP
    assert again.snapshot()["drone_obstacles"] == snap["drone_obstacles"]
    assert again.events.of(MissionRestored)[0].event.was == "reform"
    again.resume(2.0)
    assert again.coordinator.state is CS.REFORM
    # a mission not started comes back as it was, in initial
    fresh = station_with_fleet()
    fresh.set_goals([(10, 0)])
    back = station_with_fleet()
    back.restore(fresh.snapshot(), 0.0)
    assert back.coordinator.state is CS.INITIAL and back.mission.goals == [(10, 0)]


def test_the_lidars_local_map_comes_back_after_a_restart():
    cfg = StationConfig.model_validate({**CFG.model_dump(), "planner": "astar"})
    st = Station(cfg)
    layer = st.route.layer
    for _ in range(4):      # a wall seen four times from the origin, 5 m ahead
        layer.add_scan((0.0, 0.0, 0.0), -0.2, 0.01, np.full(40, 5.0), 12.0, [])
    assert layer.obstacle_cells > 0
    again = Station(cfg)
    again.restore(st.snapshot(), 0.0)
    assert np.array_equal(again.route.layer.lidar_mask(), layer.lidar_mask())
    assert np.allclose(again.route.layer.lidar.l, layer.lidar.l)


def test_a_guarded_re_form_waits_for_every_follower_at_its_final_slot():
    st = station_with_fleet()
    st.set_goals([(10, 0)])
    st.start(0.0)
    out = st.step(0.1)
    targets = {c.robot_id: c.target for c in out.commands}
    # every follower reports at the point it was sent (half a second ahead, or where it holds)
    for rid in ("r2", "r3", "r4"):
        t = targets[rid]
        st.on_robot_state(state(rid, t.x_m, t.y_m, automaton=RA.REFORMING, at_slot=True, t=0.2), 0.2)
    st.on_robot_state(state("r1", 0, 0, role=RobotRole.LEADER, automaton=RA.REFORMING, at_slot=True, t=0.2), 0.2)
    st.step(0.2)
    assert st.coordinator.state is CS.REFORM
    form_up(st, 0.3, 0.4)
    assert st.coordinator.state is CS.KEEP_FORMATION


def turn_at_first_goal(second_goal, reform_turn_deg=60.0):
    """Form up facing goal (10, 0), reach it, and step once with ``second_goal`` next."""
    cfg = CFG.model_copy(update={"mission": CFG.mission.model_copy(update={"reform_turn_deg": reform_turn_deg})})
    st = station_with_fleet(cfg=cfg)
    st.set_goals([(10, 0), second_goal])
    st.start(0.0)
    form_up(st, 0.1, 0.2)
    st.step(0.25)
    assert st.coordinator.state is CS.KEEP_FORMATION
    st.on_robot_state(state("r1", 9.9, 0.0, role=RobotRole.LEADER, automaton=RA.FORMATION, v=0.5, t=0.3), 0.3)
    return st, st.step(0.3)


def test_a_sharp_turn_at_a_goal_re_forms_the_group_facing_the_next_goal():
    """Kept rigid through a turn back, the wedge's slots swung round the leader and the leader drove
    into its own followers (experiments/turn_sweep.py: 13 collisions in one run of ten robots)."""
    from fleetd.station.events import TurnReform

    st, out = turn_at_first_goal((0, 0))                            # straight back: 180 degrees
    assert st.mission.index == 1 and st.coordinator.state is CS.REFORM
    turn = st.events.of(TurnReform)[0].event
    assert turn.index == 1 and abs(turn.turn_deg) == pytest.approx(180.0)
    assert st.group.anchor.x == pytest.approx(9.9) and abs(st.group.anchor.yaw) == pytest.approx(math.pi)
    leader = next(c for c in out.commands if c.robot_id == "r1")
    assert (leader.target.x_m, leader.target.y_m) == pytest.approx((9.9, 0.0))   # the leader holds the anchor
    assert all(c.mode is AutomatonInput.TRANSFORM for c in out.commands)
    form_up(st, 0.35, 0.4)
    assert st.coordinator.state is CS.KEEP_FORMATION                # and then it goes on


@pytest.mark.parametrize("second_goal, limit", [((20, 5), 60.0), ((10, 10), 180.0)])
def test_a_gentle_turn_or_a_turn_limit_of_180_keeps_formation(second_goal, limit):
    from fleetd.station.events import TurnReform

    st, _ = turn_at_first_goal(second_goal, limit)                  # 27 degrees; 90 with re-forming off
    assert st.mission.index == 1 and st.coordinator.state is CS.KEEP_FORMATION
    assert not st.events.of(TurnReform)


def test_a_re_form_nobody_progresses_in_ends_after_the_stall_time_and_names_who_is_short():
    from fleetd.station.events import ReformStalled

    st = station_with_fleet()
    st.set_goals([(10, 0)])
    st.start(0.0)
    st.step(0.1)
    slots = dict(zip(st.group.reform.ids, map(tuple, st.group.reform.g)))
    def report(t, r4_at):
        st.on_robot_state(state("r1", 0, 0, role=RobotRole.LEADER, automaton=RA.REFORMING, at_slot=True, t=t), t)
        for rid, (x, y) in slots.items():
            at = r4_at if rid == "r4" else (x, y)
            st.on_robot_state(state(rid, *at, automaton=RA.REFORMING, at_slot=True, t=t), t)
        st.step(t)
    stuck = (slots["r4"][0] - 3.0, slots["r4"][1])                     # r4 held 3 m short (a rock, say)
    for k in range(1, 20):
        report(0.1 + k, (stuck[0] - 0.5 + 0.1 * (k % 2), stuck[1]))    # it fidgets but comes no nearer
        if k < 16:
            assert st.coordinator.state is CS.REFORM, k
    assert st.coordinator.state is CS.KEEP_FORMATION
    assert st.events.of(ReformStalled)[0].event.robot_ids == ("r4",)
