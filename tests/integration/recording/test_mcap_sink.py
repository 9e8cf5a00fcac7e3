"""The MCAP sink on real files: a SIGKILL loses at most the last chunk's seconds, the next start
repairs what was left, and a directory that cannot be written is reported, never raised."""
import os
import signal
import subprocess
import sys
import time

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader

from fleetd.recording.mcap_sink import ChannelSpec, McapSink, is_finished
from fleetd.recording.reading import info, read
from tests.conftest import wait_for

SPEC = ChannelSpec("/count", "Count", "jsonschema", b'{"type":"object"}', "json")
WRITER = r"""
import sys, time
from pathlib import Path
from fleetd.recording.mcap_sink import ChannelSpec, McapSink
spec = ChannelSpec("/count", "Count", "jsonschema", b'{"type":"object"}', "json")
sink = McapSink(Path(sys.argv[1]), "kill", lambda seq: {"format": "test"}, flush_s=0.5)
sink.channel(spec)
n = 0
t0 = time.monotonic()
while True:
    n += 1
    sink.put("/count", n * 1000000, b'{"n": %d}' % n, sequence=n)
    if n % 20 == 0:
        print(n, time.monotonic() - t0, flush=True)
    time.sleep(0.005)
"""


def _meta(_seq):
    return {"format": "test"}


def test_sigkill_leaves_a_readable_file_and_the_next_start_repairs_it(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        while True:
            line = proc.stdout.readline()
            assert line, "the writer died"
            put, elapsed = line.split()
            if float(elapsed) >= 3.0:
                break
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        proc.kill()
    put = int(put)
    (path,) = tmp_path.glob("kill_*.mcap")
    assert not is_finished(path)

    # The mcap package's own reader opens it and reads every chunk written, then meets the torn end.
    got = []
    with open(path, "rb") as f:
        with pytest.raises(EndOfFile):
            for _schema, channel, message in NonSeekingReader(f, validate_crcs=True).iter_messages(log_time_order=False):
                got.append(message.sequence)
    assert got == list(range(1, len(got) + 1)), "what is there is whole and in order"
    # At most the last half-second chunk and the queue were lost: ~200 messages a second were put.
    assert put - len(got) <= 200 * 3, f"{put} put, {len(got)} in the file"
    assert len(got) >= 100

    # fleetd's reader says what happened, and a new sink in the directory repairs the file.
    rec, messages = read(path)
    assert sum(1 for _ in messages) == len(got) and rec.torn and not rec.finished
    sink = McapSink(tmp_path, "kill", _meta)
    wait_for(lambda: is_finished(path), 60, "the leftover to be repaired")
    sink.close()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(got)
    assert info(path)["finished"] and info(path)["messages"] == len(got)


def test_an_unwritable_directory_is_reported_and_nothing_raises(tmp_path):
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("a file where the directory should be")
    sink = McapSink(blocker / "recordings", "s", _meta, retry_s=0.2)
    sink.channel(SPEC)
    for n in range(50):
        sink.put("/count", n, b"{}")
    wait_for(lambda: not sink.status.ok, 30, "the sink to report its error")
    assert "not-a-dir" in sink.status.error and sink.status.dropped > 0
    # The directory comes back: the sink writes again by itself.
    blocker.unlink()
    deadline = time.monotonic() + 30
    while not sink.status.ok and time.monotonic() < deadline:
        sink.put("/count", 100, b"{}")
        time.sleep(0.05)
    assert sink.status.ok and sink.status.path
    sink.close()
    assert is_finished(next((tmp_path / "not-a-dir" / "recordings").glob("*.mcap")))


def _mount_tmpfs(where, options):
    where.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.strip()}): needs root, as CI runs")


def test_a_read_only_file_system_and_a_full_disk_are_reported(tmp_path):
    ro, small = tmp_path / "ro", tmp_path / "small"
    _mount_tmpfs(ro, "ro,size=1m")
    try:
        sink = McapSink(ro, "s", _meta, retry_s=0.2)
        sink.channel(SPEC)
        sink.put("/count", 1, b"{}")
        wait_for(lambda: not sink.status.ok, 30, "the read-only error")
        assert "Read-only file system" in sink.status.error
        sink.close()
    finally:
        subprocess.run(["umount", str(ro)])
    _mount_tmpfs(small, "size=256k")
    try:
        sink = McapSink(small, "s", _meta, flush_s=0.1, retry_s=0.2, chunk_bytes=16 * 1024)
        sink.channel(SPEC)
        blob = os.urandom(32 * 1024)         # does not compress: the disk fills
        deadline = time.monotonic() + 60
        n = 0
        while sink.status.ok and time.monotonic() < deadline:
            n += 1
            sink.put("/count", n, blob)
            time.sleep(0.005)
        assert not sink.status.ok and "No space left" in sink.status.error
        sink.close()
    finally:
        subprocess.run(["umount", str(small)])
