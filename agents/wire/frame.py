"""Binary camera frames: a small JSON header (`CameraFrameHeader`) and the JPEG bytes.

Layout: ``b"FLFR"  u16 schema  u32 header_len  header_json  jpeg...``.  The codec does not
decode the image (a board needs no OpenCV); the station's frame source does.
"""
from __future__ import annotations

import json
import struct

from pydantic import ValidationError

from agents.wire.codec import WireError
from agents.wire.messages import SCHEMA_VERSION, CameraFrameHeader

MAGIC = b"FLFR"
_PREFIX = struct.Struct("<4sHI")
JPEG_SOI = b"\xff\xd8"


def pack_frame(header: CameraFrameHeader, jpeg: bytes) -> bytes:
    if not jpeg.startswith(JPEG_SOI):
        raise ValueError("the image must be JPEG bytes")
    h = header.model_dump_json(by_alias=True).encode()
    return _PREFIX.pack(MAGIC, SCHEMA_VERSION, len(h)) + h + jpeg


def unpack_frame(payload: bytes) -> tuple[CameraFrameHeader, bytes]:
    """Raises `WireError` on anything that is not a frame this build reads."""
    if len(payload) < _PREFIX.size or not payload.startswith(MAGIC):
        raise WireError("malformed", "not a camera frame (bad magic)")
    _magic, version, n = _PREFIX.unpack_from(payload)
    if version != SCHEMA_VERSION:
        raise WireError("version", f"frame schema version {version} not supported")
    body = payload[_PREFIX.size:]
    if n > len(body):
        raise WireError("malformed", "frame header length exceeds the payload")
    try:
        header = CameraFrameHeader.model_validate(json.loads(body[:n]))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise WireError("malformed", f"frame header is not JSON: {exc}") from exc
    except ValidationError as exc:
        raise WireError("invalid", str(exc.errors()[0]["msg"])) from exc
    jpeg = body[n:]
    if not jpeg.startswith(JPEG_SOI):
        raise WireError("malformed", "frame image is not JPEG")
    return header, jpeg
