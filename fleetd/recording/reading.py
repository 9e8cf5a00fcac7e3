"""Reading recordings back: tolerant of a file a killed process left, summarised, exported, repaired.

`read` walks a file's records in order (`mcap`'s stream reader, chunk CRCs checked) and stops
cleanly at a torn end: what a SIGKILL leaves is every chunk written before it.  `info` is
what ``fleetd record info`` prints, `export` what ``fleetd record export`` writes, and
`repair` rewrites an unfinished file whole (summary, indexes, footer) so any MCAP reader
and Foxglove open it with its index.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import struct
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Iterable, Iterator

from mcap.exceptions import McapError
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.writer import CompressionType, Writer

from fleetd.recording.bus_topics import FRAME_ENCODING, SCAN_ENCODING, BUS_TOPICS, BusTopic
from fleetd.recording.mcap_sink import is_finished

TORN = (McapError, CRCValidationError, struct.error, EOFError, ValueError, OSError)


@dataclass
class Recording:
    """What `read` learnt of a file besides its messages."""

    path: Path
    finished: bool
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    torn: str | None = None          # why reading stopped before the end (an unfinished file)

    @property
    def fleetd(self) -> dict[str, str]:
        return self.metadata.get("fleetd", {})


def read(path: Path | str, topics: Iterable[str] | None = None) -> tuple[Recording, Iterator[tuple[Channel, Message]]]:
    """The file's `Recording` (filled in as the messages are walked) and its messages, in file order."""
    path = Path(path)
    rec = Recording(path, is_finished(path))
    wanted = None if topics is None else set(topics)

    def walk() -> Iterator[tuple[Channel, Message]]:
        with open(path, "rb") as f:
            try:
                for r in StreamReader(f, validate_crcs=True).records:
                    if isinstance(r, Schema):
                        rec.schemas[r.id] = r
                    elif isinstance(r, Channel):
                        rec.channels[r.id] = r
                    elif isinstance(r, Metadata):
                        rec.metadata[r.name] = dict(r.metadata)
                    elif isinstance(r, Message):
                        ch = rec.channels.get(r.channel_id)
                        if ch is not None and (wanted is None or ch.topic in wanted):
                            yield ch, r
            except TORN as exc:
                rec.torn = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__

    return rec, walk()


def fleetd_metadata(path: Path | str) -> dict[str, str]:
    """The file's ``fleetd`` metadata record, read without walking its messages: the sink writes it
    right after the header, before any chunk ({} when the file has none)."""
    with open(path, "rb") as f:
        try:
            for r in StreamReader(f).records:
                if isinstance(r, Metadata):
                    if r.name == "fleetd":
                        return dict(r.metadata)
                elif not isinstance(r, (Header, Schema, Channel)):
                    break                       # the chunks have begun: no record of ours
        except TORN:
            pass
    return {}


def info(path: Path | str) -> dict:
    """Channels (topic, encodings, schema, count), time range and duration (s), size and state of a file."""
    path = Path(path)
    rec, messages = read(path)
    counts: Counter[int] = Counter()
    first = last = None
    for ch, m in messages:
        counts[ch.id] += 1
        first = m.log_time if first is None else min(first, m.log_time)
        last = m.log_time if last is None else max(last, m.log_time)
    channels = []
    for cid, ch in sorted(rec.channels.items(), key=lambda kv: kv[1].topic):
        schema = rec.schemas.get(ch.schema_id)
        channels.append({"topic": ch.topic, "message_encoding": ch.message_encoding,
                         "schema": schema.name if schema else None,
                         "schema_encoding": schema.encoding if schema else None, "messages": counts[cid]})
    return {"path": str(path), "size_bytes": path.stat().st_size, "finished": rec.finished, "torn": rec.torn,
            "messages": sum(counts.values()), "start_s": None if first is None else first / 1e9,
            "end_s": None if last is None else last / 1e9,
            "duration_s": 0.0 if first is None else (last - first) / 1e9,
            "fleetd": {k: v for k, v in rec.fleetd.items() if k != "config"}, "channels": channels}


def _bus_topic(ch: Channel) -> BusTopic | None:
    if ch.metadata.get("fleetd.kind") != "bus":
        return None
    pattern = ch.metadata.get("fleetd.pattern")
    return next((t for t in BUS_TOPICS if t.pattern == pattern), None)


def decode(rec: Recording, ch: Channel, data: bytes) -> dict:
    """One message as a JSON-able dict, whatever its encoding (Foxglove's protobuf included)."""
    if ch.message_encoding == "json":
        return json.loads(data)
    if ch.message_encoding in (SCAN_ENCODING, FRAME_ENCODING):
        from fleetd.recording.bus_topics import decode_bus

        topic = _bus_topic(ch)
        if topic is None:
            raise ValueError(f"{ch.topic}: a {ch.message_encoding} channel without its bus pattern")
        return decode_bus(topic, data)
    if ch.message_encoding == "protobuf":
        from fleetd.recording.protobuf_schemas import decode_protobuf

        schema = rec.schemas[ch.schema_id]
        return decode_protobuf(schema.name, schema.data, data)
    raise ValueError(f"{ch.topic}: message encoding {ch.message_encoding!r} is not one this build reads")


def _finite(obj):
    """NaN and infinities (a beam with no return) as null: strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def _flat(d: dict, prefix: str = "") -> dict:
    out: dict = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
        elif isinstance(v, (list, tuple)):
            out[key] = json.dumps(v, separators=(",", ":"))
        else:
            out[key] = v
    return out


def export(path: Path | str, topics: list[str], fmt: str, out: IO[str]) -> int:
    """Write the messages of ``topics`` (all when empty) as JSON lines or CSV; returns how many.

    Each row starts with ``log_time_s`` and ``topic``; CSV flattens nested fields with dots
    and writes lists as JSON, its columns those of the first message (others are left out).  NaN and
    infinities (a lidar beam with no return) are written as null / empty."""
    if fmt not in ("jsonl", "csv"):
        raise ValueError(f"--format {fmt!r}: one of jsonl, csv")
    rec, messages = read(path, topics or None)
    writer = None
    n = 0
    for ch, m in messages:
        row = _finite({"log_time_s": m.log_time / 1e9, "topic": ch.topic, **decode(rec, ch, m.data)})
        if fmt == "jsonl":
            out.write(json.dumps(row, separators=(",", ":")) + "\n")
        else:
            flat = _flat(row)
            if writer is None:
                writer = csv.DictWriter(out, fieldnames=list(flat), extrasaction="ignore")
                writer.writeheader()
            writer.writerow(flat)
        n += 1
    return n


def repair(path: Path | str) -> int:
    """Rewrite an unfinished file whole, in place; returns the messages it kept."""
    path = Path(path)
    rec, messages = read(path)
    tmp = path.with_suffix(".mcap.repairing")
    n = 0
    with open(tmp, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="fleetd (repaired)")
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        metadata_written = False
        for ch, m in messages:
            if not metadata_written:
                for name, md in rec.metadata.items():
                    w.add_metadata(name, {**md, **({"repaired": "true"} if name == "fleetd" else {})})
                metadata_written = True
            if ch.id not in channel_ids:
                sid = 0
                if ch.schema_id:
                    s = rec.schemas[ch.schema_id]
                    if s.id not in schema_ids:
                        schema_ids[s.id] = w.register_schema(s.name, s.encoding, s.data)
                    sid = schema_ids[s.id]
                channel_ids[ch.id] = w.register_channel(ch.topic, ch.message_encoding, sid, dict(ch.metadata))
            w.add_message(channel_ids[ch.id], log_time=m.log_time, data=m.data, publish_time=m.publish_time,
                          sequence=m.sequence)
            n += 1
        if not metadata_written:
            for name, md in rec.metadata.items():
                w.add_metadata(name, md)
        w.finish()
    os.replace(tmp, path)
    return n


def to_text(rows: list[dict]) -> str:
    """``fleetd record info`` as a person reads it."""
    buf = io.StringIO()
    for d in rows:
        state = "finished" if d["finished"] else f"UNFINISHED ({d['torn'] or 'no footer'}; `fleetd record repair`)"
        buf.write(f"{d['path']}: {d['size_bytes'] / 1e6:.2f} MB, {d['messages']} messages, {state}\n")
        if d["start_s"] is not None:
            buf.write(f"  time {d['start_s']:.3f} .. {d['end_s']:.3f} s ({d['duration_s']:.1f} s)\n")
        f = d["fleetd"]
        if f:
            buf.write("  " + ", ".join(f"{k} {v}" for k, v in sorted(f.items())) + "\n")
        width = max((len(c["topic"]) for c in d["channels"]), default=0)
        for c in d["channels"]:
            buf.write(f"  {c['topic']:<{width}}  {c['messages']:>7}  {c['message_encoding']:<12} {c['schema']}\n")
    return buf.getvalue()
