"""`ChunkedMcapWriter` against the `mcap` package: its files read back through `mcap`'s seeking and
streaming readers (CRCs checked) with every message, index and count as `mcap`'s own `Writer`
makes them from the same calls."""
import io
import random

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.writer import CompressionType, Writer

from fleetd.recording.mcap_writer import ChunkedMcapWriter


def _calls(seed: int = 7):
    rng = random.Random(seed)
    calls = [("schema", "a.State", "jsonschema", b'{"type":"object"}'), ("schema", "b.Scan", "protobuf", b"\x0a\x01x")]
    for k in range(6):
        calls.append(("channel", f"/topic/{k}", "json" if k % 2 else "protobuf", 1 + k % 2, {"fleetd.kind": str(k)}))
    t = 1_000_000_000
    for seq in range(1, 3000):
        t += rng.randrange(0, 3_000_000)
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 300)))
        calls.append(("message", 1 + rng.randrange(6), t, data, t - rng.randrange(2), seq))
        if seq % 700 == 0:
            calls.append(("flush",))
    return calls


def _write(writer, stream, calls, finish: bool = True):
    """Make ``calls`` on ``writer``; the bytes, and after each flush the messages so far and the bytes then."""
    writer.start(profile="", library="fleetd")
    writer.add_metadata("fleetd", {"session": "s1", "config": "{}"})
    written, flushes = 0, []
    for c in calls:
        if c[0] == "schema":
            writer.register_schema(*c[1:])
        elif c[0] == "channel":
            writer.register_channel(*c[1:])
        elif c[0] == "message":
            writer.add_message(*c[1:])
            written += 1
        else:
            writer.flush()
            flushes.append((written, stream.getvalue()))
    if finish:
        writer.finish()
    return stream.getvalue(), flushes


def _read(data: bytes, seeking: bool):
    reader = SeekingReader(io.BytesIO(data), validate_crcs=True) if seeking else \
        NonSeekingReader(io.BytesIO(data), validate_crcs=True)
    msgs = [(ch.topic, ch.message_encoding, ch.metadata, s.name, m.log_time, m.publish_time, m.sequence, m.data)
            for s, ch, m in reader.iter_messages(log_time_order=False)]
    return reader, msgs


def test_its_files_read_back_as_the_mcap_packages_own():
    calls = _calls()
    theirs, ours = io.BytesIO(), io.BytesIO()
    theirs_data, _ = _write(Writer(theirs, chunk_size=64 * 1024, compression=CompressionType.ZSTD), theirs, calls)
    ours_data, _ = _write(ChunkedMcapWriter(ours, chunk_size=64 * 1024), ours, calls)
    for seeking in (True, False):
        _, a = _read(theirs_data, seeking)
        _, b = _read(ours_data, seeking)
        assert len(b) == sum(1 for c in calls if c[0] == "message") and a == b
    ra, rb = SeekingReader(io.BytesIO(theirs_data)), SeekingReader(io.BytesIO(ours_data))
    sa, sb = ra.get_summary(), rb.get_summary()
    assert sa.statistics == sb.statistics
    assert sb.statistics.chunk_count > 4
    assert [(c.message_start_time, c.message_end_time, c.uncompressed_size, sorted(c.message_index_offsets))
            for c in sa.chunk_indexes] == \
        [(c.message_start_time, c.message_end_time, c.uncompressed_size, sorted(c.message_index_offsets))
         for c in sb.chunk_indexes]
    assert [(m.name, m.metadata) for m in rb.iter_metadata()] == [("fleetd", {"session": "s1", "config": "{}"})]
    # the indexes are used: messages in log-time order, one topic
    for topics in (None, ["/topic/3"]):
        assert [m.sequence for _, _, m in rb.iter_messages(topics=topics, log_time_order=True)] == \
            [m.sequence for _, _, m in ra.iter_messages(topics=topics, log_time_order=True)]


def test_a_file_cut_after_a_flush_streams_every_flushed_message():
    """What a killed process leaves: everything up to the last flush reads back."""
    out = io.BytesIO()
    _, flushes = _write(ChunkedMcapWriter(out, chunk_size=1 << 30), out, _calls(), finish=False)
    flushed, cut = flushes[-1]
    got = []
    with pytest.raises(EndOfFile):
        for _, _, m in NonSeekingReader(io.BytesIO(cut), validate_crcs=True).iter_messages(log_time_order=False):
            got.append(m.sequence)
    assert flushed > 2000 and got == list(range(1, flushed + 1))
