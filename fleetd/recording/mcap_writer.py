"""A chunked, zstd-compressed MCAP writer for the recorder's hot path.

The `mcap` package's `Writer` builds every message as a dataclass and writes its fields one
`struct.pack` at a time (about 7 µs a message here: most of the recorder's writer thread at
the ~300 messages a second of the default scenario).  This writer packs a message record in
one call and keeps each chunk's message index as an array, and writes everything else, rarely
and once, through `mcap`'s own record classes.  Its files are what `mcap`'s `Writer` makes with
its defaults (schemas and channels inside the chunks, message and chunk indexes, statistics,
summary offsets, chunk and summary CRCs); the tests read them back with `mcap`'s readers.

Times are nanoseconds, as in the format.  Not thread-safe: one thread writes (`McapSink`'s).
"""
from __future__ import annotations

import struct
import sys
import zlib
from array import array
from typing import BinaryIO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Metadata, MetadataIndex, Schema,
                          Statistics, SummaryOffset)
from mcap.writer import MCAP0_MAGIC, Opcode

# A message record's head: opcode, record length, channel id, sequence, log time, publish time.
_MESSAGE = struct.Struct("<BQHIQQ")
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
_MESSAGE_INDEX = struct.Struct("<BQHI")       # opcode, record length, channel id, records' byte length
_LITTLE = sys.byteorder == "little"


class ChunkedMcapWriter:
    def __init__(self, stream: BinaryIO, chunk_size: int = 4 * 1024 * 1024, zstd_level: int = 1):
        """``chunk_size``: a chunk is finished once its uncompressed records pass this many bytes
        (and at every `flush`).  ``zstd_level`` 1: on a recording's one-second chunks it took 0.43 ms
        a chunk against level 3's 0.62 (the `mcap` package's), for the same size (0.267 of the
        records against 0.272)."""
        self._stream = stream
        self.chunk_size = chunk_size
        self._zstd = zstandard.ZstdCompressor(level=zstd_level)
        self._chunk = bytearray()
        self._index: dict[int, array] = {}         # channel -> log time, offset, log time, offset, ...
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}          # channel -> messages written
        self._start_ns: int | None = None
        self._end_ns = 0

    # ------------------------------------------------------------ records
    def start(self, profile: str = "", library: str = "fleetd") -> None:
        self._stream.write(MCAP0_MAGIC)
        self._write(Header(profile, library))

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        offset = self._stream.tell()
        length = self._write(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._chunk += _record(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata or {}))
        self._channels.append(channel)
        self._chunk += _record(channel)
        return channel.id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
        chunk = self._chunk
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = array("Q")
        index.append(log_time)
        index.append(len(chunk))
        chunk += _MESSAGE.pack(Opcode.MESSAGE, _MESSAGE_FIELDS + len(data), channel_id, sequence, log_time,
                               publish_time)
        chunk += data
        if len(chunk) >= self.chunk_size:
            self._finish_chunk()

    def flush(self) -> None:
        """Finish the chunk in hand (if it holds a message) and flush the stream: what a killed
        process leaves is readable up to here."""
        self._finish_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """The last chunk, the data end, the summary and the footer (the stream stays open)."""
        self._finish_chunk()
        self._write(DataEnd(0))
        summary_start = self._stream.tell()
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records) -> None:
            begin = summary.count
            for r in records:
                r.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                         group_length=summary.count - begin))

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        group(Opcode.STATISTICS, [Statistics(
            message_count=sum(self._counts.values()), schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=0, metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunk_indexes), message_start_time=self._start_ns or 0,
            message_end_time=self._end_ns, channel_message_counts=dict(sorted(self._counts.items())))])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + summary.count
        for o in offsets:
            o.write(summary)
        data = summary.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start),
                         zlib.crc32(data))
        self._stream.write(data)
        self._write(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc))
        self._stream.write(MCAP0_MAGIC)

    # ------------------------------------------------------------ inside
    def _write(self, record) -> int:
        data = _record(record)
        self._stream.write(data)
        return len(data)

    def _finish_chunk(self) -> None:
        if not self._index:
            return                      # schemas and channels alone wait for the first message
        raw, index = bytes(self._chunk), self._index
        self._chunk, self._index = bytearray(), {}
        start = min(min(ix[0::2]) for ix in index.values())
        end = max(max(ix[0::2]) for ix in index.values())
        compressed = self._zstd.compress(raw)
        chunk_offset = self._stream.tell()
        chunk_length = self._write(Chunk(message_start_time=start, message_end_time=end, uncompressed_size=len(raw),
                                         uncompressed_crc=zlib.crc32(raw), compression="zstd", data=compressed))
        index_offsets, at = {}, chunk_offset + chunk_length
        for channel_id in sorted(index):
            ix = index[channel_id]
            if not _LITTLE:
                ix.byteswap()
            records = ix.tobytes()
            self._stream.write(_MESSAGE_INDEX.pack(Opcode.MESSAGE_INDEX, 2 + 4 + len(records), channel_id,
                                                   len(records)))
            self._stream.write(records)
            index_offsets[channel_id] = at
            at += _MESSAGE_INDEX.size + len(records)
            self._counts[channel_id] = self._counts.get(channel_id, 0) + len(ix) // 2
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_offset,
            chunk_length=chunk_length, message_index_offsets=index_offsets,
            message_index_length=at - chunk_offset - chunk_length, compression="zstd",
            compressed_size=len(compressed), uncompressed_size=len(raw)))
        self._start_ns = start if self._start_ns is None else min(self._start_ns, start)
        self._end_ns = max(self._end_ns, end)


def _record(record) -> bytes:
    b = RecordBuilder()
    record.write(b)
    return b.end()
