"""Encode and decode wire messages.

`encode` turns any message into bytes.  `decode` turns bytes into the expected message
type or raises `WireError`; the bus decodes through `agents.transport.drops.DropCounter`,
which never raises, returns ``None`` for a bad payload and counts it by key expression and
reason, so a malformed or wrong-version message can never break a loop.
"""
from __future__ import annotations

from typing import TypeVar

from pydantic import ValidationError

from agents.wire.messages import LidarScan, WireModel
from agents.wire.scan import MAGIC, ScanFormatError, pack_scan, unpack_scan

M = TypeVar("M", bound=WireModel)


class WireError(ValueError):
    """A payload that is not a valid message of the expected type; ``reason`` is a short tag."""

    def __init__(self, reason: str, detail: str):
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


def encode(msg: WireModel) -> bytes:
    if isinstance(msg, LidarScan):
        return pack_scan(msg)
    return msg.model_dump_json(by_alias=True).encode()


def decode(payload: bytes, expected: type[M]) -> M:
    """Decode ``payload`` as ``expected``; raises `WireError` naming why it cannot."""
    if expected is LidarScan:
        if not payload.startswith(MAGIC):
            raise WireError("malformed", "a lidar scan must start with the FLSC magic")
        try:
            return unpack_scan(payload)  # type: ignore[return-value]
        except ScanFormatError as exc:
            reason = "version" if "version" in str(exc) else "malformed"
            raise WireError(reason, str(exc)) from exc
        except ValidationError as exc:
            raise WireError("invalid", _first_error(exc)) from exc
    try:
        return expected.model_validate_json(payload)
    except ValidationError as exc:
        errors = exc.errors()
        if any(e["type"] == "json_invalid" for e in errors):
            raise WireError("malformed", _first_error(exc)) from exc
        if any(tuple(e["loc"][:1]) == ("schema",) for e in errors):
            raise WireError("version", _first_error(exc)) from exc
        if any(e["loc"][:1] == ("kind",) for e in errors):
            raise WireError("wrong_kind", _first_error(exc)) from exc
        raise WireError("invalid", _first_error(exc)) from exc


def _first_error(exc: ValidationError) -> str:
    e = exc.errors()[0]
    where = ".".join(str(p) for p in e["loc"]) or "payload"
    return f"{where}: {e['msg']}"
