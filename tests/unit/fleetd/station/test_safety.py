import pytest

from agents.geometry import Pose
from agents.wire.messages import AutomatonInput
from fleetd.config import SafetyConfig
from fleetd.station.events import EStop, EventLog
from fleetd.station.group import Slot
from fleetd.station.safety import Safety


def test_commands_expire_and_their_numbers_only_grow():
    s = Safety(SafetyConfig(command_ttl_s=0.4), "st", EventLog())
    slots = {"r1": Slot(Pose(1, 2, 0.5), 0.3, 0.1, 0.8), "r2": Slot(Pose(0, 0, 0))}
    a = s.slot_commands(10.0, slots, AutomatonInput.MOVEMENT)
    b = s.slot_commands(10.05, slots, AutomatonInput.MOVEMENT)
    assert [c.robot_id for c in a] == ["r1", "r2"]
    assert all(c.deadline_s == pytest.approx(c.stamp_s + 0.4) for c in a + b)
    assert [c.seq for c in a + b] == [1, 2, 3, 4]
    assert (a[0].target.x_m, a[0].target.y_m, a[0].v_ref_mps, a[0].speed_limit_mps) == (1, 2, 0.3, 0.8)


def test_heartbeat_at_its_rate():
    s = Safety(SafetyConfig(heartbeat_hz=10.0), "st", EventLog())
    beats = [s.heartbeat(t / 100, "initial") for t in range(0, 100, 5)]   # 20 Hz ticks over 1 s
    sent = [b for b in beats if b is not None]
    assert len(sent) == 10 and [b.seq for b in sent] == list(range(1, 11))
    # a loop ticking at the heartbeat's own rate with jitter beats on every tick
    s = Safety(SafetyConfig(heartbeat_hz=20.0), "st", EventLog())
    ticks = [0.05 * k + (0.004 if k % 2 else -0.004) for k in range(1, 21)]
    assert all(s.heartbeat(t, "initial") is not None for t in ticks)


def test_a_release_is_sent_at_once_with_its_time():
    s = Safety(SafetyConfig(), "st", EventLog())
    assert s.group_command(0.0).released_at_s == 0.0
    assert s.group_command(0.3) is None
    s.release(0.4)
    g = s.group_command(0.4)
    assert g is not None and g.released_at_s == 0.4 and not g.estop
    assert s.group_command(1.6).released_at_s == 0.4      # and repeated with it


def test_estop_is_a_latch_sent_at_once_repeated_and_recorded():
    log = EventLog()
    s = Safety(SafetyConfig(), "st", log)
    assert s.group_command(0.0).estop is False          # the first is due at once
    assert s.group_command(0.5) is None
    s.set_estop(True, 0.6, "operator stop")
    s.set_estop(True, 0.7, "operator stop")             # already on: no change, nothing recorded
    g = s.group_command(0.7)
    assert g.estop and g.reason == "operator stop" and g.seq == 1
    assert s.group_command(1.0) is None and s.group_command(1.75).estop   # repeated every second
    s.set_estop(False, 2.0, "mission started")
    assert s.group_command(2.0).estop is False
    assert [(e.event.engaged, e.stamp_s) for e in log.of(EStop)] == [(True, 0.6), (False, 2.0)]


def test_every_message_carries_the_sessions_epoch():
    s = Safety(SafetyConfig(), "st", EventLog(), epoch=42)
    slots = {"r1": Slot(Pose(1.0, 2.0, 0.0), 0.3, 0.0, 0.8)}
    assert s.slot_commands(0.0, slots, AutomatonInput.MOVEMENT)[0].epoch == 42
    assert s.heartbeat(0.0, "initial").epoch == 42 and s.group_command(0.0).epoch == 42
