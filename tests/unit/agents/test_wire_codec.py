import json
import math

import pytest

from agents.transport.drops import DropCounter
from agents.wire import (
    GroupCommand,
    LidarScan,
    RobotState,
    SlotCommand,
    StationHeartbeat,
    VelocityCommand,
    WireError,
    decode,
    encode,
)
from agents.wire.messages import AutomatonInput, Pose2D, RobotAutomatonState, RobotRole

POSE = Pose2D(x_m=1.5, y_m=-2.0, yaw_rad=0.3)

SAMPLES = [
    RobotState(stamp_s=1.0, robot_id="r1", role=RobotRole.LEADER, pose=POSE, v_mps=0.5, omega_radps=0.1,
               var_x_m2=0.01, var_y_m2=0.01, var_yaw_rad2=0.001, automaton=RobotAutomatonState.FORMATION),
    SlotCommand(stamp_s=2.0, deadline_s=2.5, seq=7, robot_id="r2", mode=AutomatonInput.TRANSFORM, target=POSE,
                v_ref_mps=0.4, omega_ref_radps=0.0, speed_limit_mps=1.0),
    VelocityCommand(stamp_s=3.0, deadline_s=3.5, robot_id="r3", v_mps=0.2, omega_radps=-0.4),
    GroupCommand(stamp_s=4.0, seq=1, estop=True, reason="operator stop"),
    StationHeartbeat(stamp_s=5.0, station_id="st", coordinator_state="initial", seq=9),
    LidarScan(stamp_s=6.0, robot_id="r1", angle_min_rad=-math.pi, angle_increment_rad=math.pi / 2,
              range_max_m=12.0, ranges_m=(1.0, math.inf, 3.25, 11.5)),
]


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip(msg):
    assert decode(encode(msg), type(msg)) == msg


def test_scan_is_compact_binary():
    scan = LidarScan(stamp_s=0.0, robot_id="r1", angle_min_rad=0.0, angle_increment_rad=0.01,
                     range_max_m=10.0, ranges_m=tuple(1.0 + 8.0 * abs(math.sin(i * 0.37)) for i in range(360)))
    payload = encode(scan)
    assert payload[:4] == b"FLSC"
    assert len(payload) < 360 * 4 + 300
    assert len(payload) < len(scan.model_dump_json(by_alias=True)) / 2


def test_every_message_carries_stamp_and_schema():
    for msg in SAMPLES[:-1]:
        body = json.loads(encode(msg))
        assert body["schema"] == 1 and "stamp_s" in body


@pytest.mark.parametrize("payload,reason", [
    (b"not json", "malformed"),
    (b"{\"kind\": \"slot_command\"", "malformed"),
    (b"[]", "invalid"),
    (b"{}", "invalid"),
])
def test_malformed_payloads_raise_wire_error(payload, reason):
    with pytest.raises(WireError) as err:
        decode(payload, SlotCommand)
    assert err.value.reason == reason


def test_wrong_version_is_named():
    body = json.loads(encode(SAMPLES[1]))
    body["schema"] = 99
    with pytest.raises(WireError) as err:
        decode(json.dumps(body).encode(), SlotCommand)
    assert err.value.reason == "version"
    assert "99" in str(err.value)


def test_wrong_kind_is_named():
    with pytest.raises(WireError) as err:
        decode(encode(SAMPLES[2]), SlotCommand)   # a velocity command where a slot command is expected
    assert err.value.reason in ("wrong_kind", "invalid")


def test_non_finite_values_are_rejected():
    body = json.loads(encode(SAMPLES[2]))
    body["v_mps"] = float("nan")
    with pytest.raises(WireError):
        decode(json.dumps(body).encode(), VelocityCommand)


@pytest.mark.parametrize("payload", [b"", b"FLSC", b"FLSC\x01\x00\xff\xff\xff\xff", b"XXXX" + b"\x00" * 20,
                                     b"FLSC\x02\x00\x02\x00\x00\x00{}"])
def test_bad_scan_bytes_raise_wire_error(payload):
    with pytest.raises(WireError):
        decode(payload, LidarScan)


def test_drop_counter_never_raises_and_counts_by_reason():
    drops = DropCounter()
    assert drops.decode("k/a", b"garbage", SlotCommand) is None
    assert drops.decode("k/a", b"{}", SlotCommand) is None
    good = drops.decode("k/a", encode(SAMPLES[1]), SlotCommand)
    assert good == SAMPLES[1]
    assert drops.total == 2
    assert drops.by_reason() == {"malformed": 1, "invalid": 1}
    assert "k/a" in drops.last_error


def test_a_flood_of_forged_keys_keeps_the_drop_counter_bounded():
    from agents.transport.drops import MAX_KEYS

    drops = DropCounter()
    for k in range(5 * MAX_KEYS):
        drops.decode(f"fleet/f/robot/ghost{k}/state", b"garbage", SlotCommand)
    assert drops.total == 5 * MAX_KEYS and drops.by_reason() == {"malformed": 5 * MAX_KEYS}
    assert len(drops._counts) <= MAX_KEYS + 1
