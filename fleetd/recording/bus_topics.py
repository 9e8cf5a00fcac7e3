"""The bus messages a recording holds: each on its own key expression as topic, in its wire bytes.

A channel's schema is the message's JSON Schema (from its pydantic model).  Most messages
travel as JSON (``message_encoding`` "json"); the lidar scan and the camera frame travel in
their compact binary layouts ("fleetd-scan", "fleetd-frame": `agents.wire.scan`,
`agents.wire.frame`), whose schema describes the JSON header they carry.
"""
from __future__ import annotations

import base64
import json
import re
from dataclasses import dataclass

from pydantic import BaseModel

from agents.wire.agent_info import AgentInfo
from agents.wire.codec import decode
from agents.wire.frame import unpack_frame
from agents.wire.keys import FleetKeys
from agents.wire.messages import (
    CameraFix, CameraFrameHeader, CollisionEvent, GroupCommand, LidarScan, RejoinRequest, RobotState, SimClock,
    SimTruth, SlamFix, SlotCommand, StationHeartbeat,
)

SCAN_ENCODING = "fleetd-scan"
FRAME_ENCODING = "fleetd-frame"


@dataclass(frozen=True)
class BusTopic:
    """One kind of bus message: its key under the fleet's root (``*`` for an id), model and encoding."""

    pattern: str
    model: type[BaseModel]
    encoding: str = "json"

    def matches(self, root: str, key: str) -> bool:
        return _regex(root, self.pattern).fullmatch(key) is not None

    def schema_json(self) -> bytes:
        schema = self.model.model_json_schema(by_alias=True)
        if self.encoding == SCAN_ENCODING:
            schema["description"] = ("agents/wire/scan.py: b'FLSC', u16 schema, u32 header length, this header "
                                     "as JSON (without ranges_m), then ranges_m as little-endian float32")
        elif self.encoding == FRAME_ENCODING:
            schema["description"] = ("agents/wire/frame.py: b'FLFR', u16 schema, u32 header length, this header "
                                     "as JSON, then the JPEG image")
        return json.dumps(schema, separators=(",", ":")).encode()


BUS_TOPICS: tuple[BusTopic, ...] = (
    BusTopic("robot/*/state", RobotState),
    BusTopic("robot/*/scan", LidarScan, SCAN_ENCODING),
    BusTopic("robot/*/info", AgentInfo),
    BusTopic("robot/*/cmd", SlotCommand),
    BusTopic("robot/*/rejoin", RejoinRequest),
    BusTopic("robot/*/camera_fix", CameraFix),
    BusTopic("robot/*/slam_fix", SlamFix),
    BusTopic("group/cmd", GroupCommand),
    BusTopic("station/heartbeat", StationHeartbeat),
    BusTopic("drone/*/frame", CameraFrameHeader, FRAME_ENCODING),
    BusTopic("sim/clock", SimClock),
    BusTopic("sim/truth", SimTruth),
    BusTopic("sim/collision", CollisionEvent),
)


def _regex(root: str, pattern: str) -> re.Pattern:
    return re.compile(re.escape(f"{root}/") + re.escape(pattern).replace(r"\*", r"[^/]+"))


def topic_of(keys: FleetKeys, key: str) -> BusTopic | None:
    """The recorded kind of a bus key, or None for one a recording does not hold."""
    for t in BUS_TOPICS:
        if t.matches(keys.root, key):
            return t
    return None


def subscriptions(keys: FleetKeys) -> list[str]:
    """The key expressions a recorder subscribes to: every topic above."""
    return [f"{keys.root}/{t.pattern}" for t in BUS_TOPICS]


def decode_bus(topic: BusTopic, data: bytes) -> dict:
    """A recorded message as a JSON-able dict (the frame's JPEG as base64 under ``jpeg_b64``);
    raises `agents.wire.codec.WireError` when it does not decode."""
    if topic.encoding == FRAME_ENCODING:
        header, jpeg = unpack_frame(data)
        return {**header.model_dump(mode="json", by_alias=True), "jpeg_b64": base64.b64encode(jpeg).decode()}
    if topic.model is AgentInfo:
        return AgentInfo.model_validate_json(data).model_dump(mode="json", by_alias=True)
    return decode(data, topic.model).model_dump(mode="json", by_alias=True)  # type: ignore[arg-type]
