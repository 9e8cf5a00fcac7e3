"""What an agent says about itself: its build, so the station can tell boards that run
another version (`AgentInfo`, on ``robot/<id>/info``, every few seconds).

Unlike every other message it is read by every version: unknown fields are ignored and any
``schema`` is taken, because it is how a station learns that a board speaks another wire
schema, which it then refuses by name instead of dropping its states as malformed.  Fields
are only ever added to it, never renamed or removed.
"""
from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from agents.wire.messages import SCHEMA_VERSION, Finite, RobotId


class AgentInfo(BaseModel):
    """Agent -> station: the agent's build.  ``stamp_s`` on the fleet clock."""

    model_config = ConfigDict(frozen=True, extra="ignore", validate_by_name=True, serialize_by_alias=True)

    schema_: int = Field(default=SCHEMA_VERSION, alias="schema")
    kind: Literal["agent_info"] = "agent_info"
    stamp_s: Finite
    robot_id: RobotId
    # The installed fleetd distribution's version (PEP 440), e.g. "0.1.0" or "0.2.0.dev3+g1a2b3c4".
    version: str = Field(min_length=1, max_length=64)
    driver: str = Field(default="", max_length=32)
    # Where it runs: the interpreter ("3.11.2") and the machine ("aarch64", "x86_64").
    python: str = Field(default="", max_length=32)
    machine: str = Field(default="", max_length=32)
