"""`DropCounter`: what the bus dropped, by key expression and reason (undecodable, wrong schema, ...).

A malformed message is dropped and counted, never raised into a callback: fleetd shows the
counts in ``GET /api/v1/fleet`` (``bus_dropped``) and an agent in its state.
"""
from __future__ import annotations

import threading
from collections import Counter
from typing import TypeVar

from agents.wire.codec import WireError, decode
from agents.wire.messages import WireModel

M = TypeVar("M", bound=WireModel)


MAX_KEYS = 256                 # (key, reason) pairs counted apart
OTHER_KEYS = "(other keys)"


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
        """Count a message dropped for a reason found after decoding (e.g. an id that does not match its key).
        At most ``MAX_KEYS`` keys are told apart: beyond, drops count under ``OTHER_KEYS`` (a flood
        of forged keys must not grow the counter without bound)."""
        with self._lock:
            if (key_expr, reason) not in self._counts and len(self._counts) >= MAX_KEYS:
                key_expr = OTHER_KEYS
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
