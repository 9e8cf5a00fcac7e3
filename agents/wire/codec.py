"""Encode and decode wire messages; count what is dropped.

`encode` turns any message into bytes.  `decode` turns bytes into the expected message
type or raises `WireError`; `DropCounter.decode` is what bus callbacks use: it never
raises, returns ``None`` for a bad payload and counts it by key expression and reason,
so a malformed or wrong-version message can never break a loop.
"""
from __future__ import annotations

import threading
from collections import Counter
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


class DropCounter:
    """Thread-safe counts of dropped payloads by ``(key_expr, reason)``."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: Counter[tuple[str, str]] = Counter()
        self.last_error: str = ""

    def decode(self, key_expr: str, payload: bytes, expected: type[M]) -> M | None:
        try:
            return decode(payload, expected)
        except WireError as exc:
            self.count(key_expr, exc.reason, str(exc))
            return None

    def count(self, key_expr: str, reason: str, detail: str = "") -> None:
        """Count a message dropped for a reason found after decoding (e.g. an id that does not match its key)."""
        with self._lock:
            self._counts[(key_expr, reason)] += 1
            self.last_error = f"{key_expr}: {detail or reason}"

    @property
    def total(self) -> int:
        with self._lock:
            return sum(self._counts.values())

    def by_reason(self) -> dict[str, int]:
        with self._lock:
            out: Counter[str] = Counter()
            for (_, reason), n in self._counts.items():
                out[reason] += n
            return dict(out)
