"""Compact binary encoding of `LidarScan`: a small JSON header and the ranges as float32.

Layout (little-endian)::

    b"FLSC"  u16 schema  u32 header_len  header_json[header_len]  float32[n] ranges_m

The header carries every field but the ranges; ``n`` follows from the payload length.
A 360-beam scan is 1.5 KB instead of ~7 KB as JSON.
"""
from __future__ import annotations

import json
import struct

import numpy as np

from agents.wire.messages import SCHEMA_VERSION, LidarScan

MAGIC = b"FLSC"
_PREFIX = struct.Struct("<4sHI")


class ScanFormatError(ValueError):
    """The bytes are not a scan this build can read."""


def pack_scan(scan: LidarScan) -> bytes:
    header = scan.model_dump(mode="json", by_alias=True, exclude={"ranges_m"})
    header_bytes = json.dumps(header, separators=(",", ":")).encode()
    ranges = np.asarray(scan.ranges_m, dtype="<f4").tobytes()
    return _PREFIX.pack(MAGIC, SCHEMA_VERSION, len(header_bytes)) + header_bytes + ranges


def unpack_scan(payload: bytes) -> LidarScan:
    """Decode a scan; raises `ScanFormatError` or pydantic's ValidationError on bad bytes."""
    if len(payload) < _PREFIX.size:
        raise ScanFormatError(f"scan payload of {len(payload)} bytes is shorter than its prefix")
    magic, version, header_len = _PREFIX.unpack_from(payload)
    if magic != MAGIC:
        raise ScanFormatError("not a scan (bad magic)")
    if version != SCHEMA_VERSION:
        raise ScanFormatError(f"scan schema version {version} not supported")
    body = payload[_PREFIX.size:]
    if header_len > len(body) or (len(body) - header_len) % 4:
        raise ScanFormatError("scan header length does not match the payload")
    try:
        header = json.loads(body[:header_len])
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScanFormatError(f"scan header is not JSON: {exc}") from exc
    if not isinstance(header, dict):
        raise ScanFormatError("scan header is not an object")
    ranges = np.frombuffer(body[header_len:], dtype="<f4").astype(float)
    header["ranges_m"] = tuple(ranges.tolist())
    return LidarScan.model_validate(header)
