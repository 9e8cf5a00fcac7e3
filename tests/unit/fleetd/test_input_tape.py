"""The station's input tape: each kind of input survives JSON exactly, and a fresh station fed a
taped run takes the same decisions (the property `fleetd replay` stands on)."""
import json
import math

import numpy as np
import pytest

from agents.wire.agent_info import AgentInfo
from agents.wire.codec import decode, encode
from agents.wire.messages import LidarScan, Pose2D, RobotRole
from fleetd.mapping.map_matching import Similarity2D
from fleetd.mapping.map_tie import TieOutcome
from fleetd.station import CommandRefused, Station
from fleetd.station.input_tape import INPUT_KINDS, TapedStation, apply_input, encode_input
from tests.unit.fleetd.test_station import CFG, state

SCAN = LidarScan(stamp_s=1.0, robot_id="r1", angle_min_rad=-math.pi, angle_increment_rad=math.pi / 180,
                 range_max_m=12.0, ranges_m=tuple([1.0 / 3.0, math.inf, 2.5] * 120),
                 pose=Pose2D(x_m=0.1, y_m=0.2, yaw_rad=0.3), odom=Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0))


def _through_json(kind, args):
    return json.loads(json.dumps({"args": encode_input(kind, args)}))["args"]


class Spy(Station):
    """Keeps the arguments each input arrives with."""

    def __init__(self, cfg):
        super().__init__(cfg)
        self.got = []

    def on_scan(self, scan, now):
        self.got.append(("scan", scan, now))

    def on_map_layers(self, obstacles_m, version, frames_used, now):
        self.got.append(("map_layers", obstacles_m, version, frames_used, now))

    def on_map_tie(self, outcome, now):
        self.got.append(("map_tie", outcome, now))


def test_a_scan_comes_back_bit_for_bit_infinite_beams_too():
    spy = Spy(CFG)
    apply_input(spy, "scan", 1.0000000000000002, _through_json("scan", (SCAN,)))
    _, scan, now = spy.got[0]
    assert scan == SCAN and now == 1.0000000000000002


def test_a_scan_taped_as_its_wire_bytes_comes_back_as_the_station_took_it():
    """Over the bus the station takes the scan its float32 wire bytes decode to; a replay of those
    bytes gives it that scan again (and a state's JSON its state)."""
    spy = Spy(CFG)
    taken = decode(encode(SCAN), LidarScan)
    apply_input(spy, "scan", 1.5, {"wire": encode(SCAN)})
    assert spy.got[0][1] == taken and spy.got[0][1] != SCAN      # float32 ranges, not SCAN's
    st = Station(CFG)
    apply_input(st, "robot_state", 0.5, {"wire": encode(state("r1", 1.0 / 3.0, 0.0))})
    assert st.fleet.robots["r1"].state == state("r1", 1.0 / 3.0, 0.0)


def test_map_layers_and_ties_come_back_exactly():
    spy = Spy(CFG)
    poly = np.array([[1.0 / 3.0, 2.0], [5.0, 2.0 / 7.0], [4.0, 4.0]])
    apply_input(spy, "map_layers", 2.0, _through_json("map_layers", ([poly], 7, 12)))
    tie = TieOutcome(3.0, True, Similarity2D(0.01, 0.5, -0.25, 1.001), 0.8, 40, 0.3, "")
    apply_input(spy, "map_tie", 3.0, _through_json("map_tie", (tie,)))
    (_, obstacles, version, frames, _), (_, outcome, _) = spy.got
    assert np.array_equal(obstacles[0], poly) and (version, frames) == (7, 12)
    assert outcome == tie


def test_an_unknown_kind_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown station input 'warp'"):
        encode_input("warp", ())
    with pytest.raises(ValueError, match="known: robot_state"):
        apply_input(Station(CFG), "warp", 0.0, {})


def test_a_taped_station_replays_into_the_same_decisions_and_commands():
    tape = []
    st = TapedStation(CFG, lambda kind, now, args: tape.append((kind, now, _through_json(kind, args))))
    info = AgentInfo(stamp_s=0.0, robot_id="r2", version="0.0.1")
    st.on_presence("r1", True, 0.0)
    st.on_presence("r2", True, 0.0)
    st.on_agent_info(info, 0.0)
    st.on_robot_state(state("r1", 0.0, 0.0, role=RobotRole.LEADER), 0.0)
    st.on_robot_state(state("r2", -2.0, 1.0), 0.0)
    st.set_goals([(6.0, 0.0), (6.0, 6.0)], now=0.0)
    st.start(0.05)
    with pytest.raises(CommandRefused):
        st.resume(0.06)                          # refused in reform: refused again in the replay
    commands = []
    for k in range(1, 400):
        t = k * 0.05
        x = min(6.0, 0.02 * k)
        st.on_robot_state(state("r1", x, 0.0, role=RobotRole.LEADER, t=t), t)
        st.on_robot_state(state("r2", x - 2.0, 1.0, at_slot=True, t=t), t)
        st.on_scan(SCAN.model_copy(update={"stamp_s": t}), t)
        if k == 200:
            st.set_formation("column", t)
        commands.append(st.step(t).commands)
    st.on_collision("r1", "r2", "robot", 20.0)
    assert {kind for kind, _, _ in tape} >= {"presence", "agent_info", "set_goals", "start", "resume", "robot_state",
                                              "scan", "set_formation", "step", "collision"}
    assert {kind for kind, _, _ in tape} <= set(INPUT_KINDS)

    fresh = Station(CFG)
    replayed = []
    for kind, now, args in tape:
        out = apply_input(fresh, kind, now, args)
        if kind == "step":
            replayed.append(out.commands)
    def log(s):
        return [(e.seq, e.stamp_s, e.event) for e in s.events.after(0)]
    recorded, again = log(st), log(fresh)
    assert len(recorded) > 10 and [e[2].kind for e in recorded].count("coordinator_transition") >= 2
    strip = lambda rows: [(s, t, {k: v for k, v in e.data().items() if k != "planning_ms"}, e.kind)  # noqa: E731
                          for s, t, e in rows]
    assert strip(recorded) == strip(again)
    assert replayed == commands
