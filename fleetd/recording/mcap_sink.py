"""MCAP files written off the control loop: chunked, zstd, a chunk at least every ``flush_s``
(through `ChunkedMcapWriter`).

`McapSink.put` only appends to a bounded queue (it never blocks and never raises: when the
queue is full the message is dropped and counted); a writer thread encodes what was handed
over lazily, writes it and finishes a chunk every ``flush_s`` seconds, so a process killed
with SIGKILL loses at most the last ``flush_s`` (plus the queue's last ``WAKE_S``).
Such a file lacks its summary; `fleetd.recording.reading.repair` rewrites it whole, which
the next start of the sink does for every unfinished file in its directory.

A file that cannot be written (directory missing or read-only, disk full) is reported in
`status` and the log; the sink keeps taking messages (and dropping them) and tries again
every ``retry_s``.  Each file starts with a ``fleetd`` metadata record (the session, the
station's build and config): `fleetd replay` needs nothing else.
"""
from __future__ import annotations

import logging
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

from fleetd.recording.mcap_writer import ChunkedMcapWriter

log = logging.getLogger(__name__)
MCAP_MAGIC = b"\x89MCAP0\r\n"
Payload = bytes | Callable[[], bytes | str]
ROTATE = object()          # in the queue: the file ends here
# The writer drains the queue this often (s).  Waking every 50 ms instead cost a headless run
# 12 % more CPU for the same messages (the two threads trading the GIL); half a second is
# inside ``flush_s`` and cost nothing measurable.
WAKE_S = 0.5


@dataclass(frozen=True)
class ChannelSpec:
    """A channel of every file: topic, schema (name, encoding, bytes or a function making them) and
    the message encoding."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes | Callable[[], bytes]
    message_encoding: str
    metadata: tuple[tuple[str, str], ...] = ()


@dataclass
class SinkStatus:
    """What the recorder reports in ``GET /api/v1/fleet``."""

    enabled: bool = True
    ok: bool = True
    path: str | None = None          # the file being written
    error: str | None = None         # why nothing is written now
    files: int = 0                   # files written this session
    messages: int = 0                # written this session
    bytes: int = 0                   # of the files written this session (closed ones and the open one)
    dropped: int = 0                 # handed over but not written (queue full, or no file)
    writer_cpu_s: float = 0.0        # CPU the writer's thread used this session (encoding, writing)


@dataclass
class _File:
    path: Path
    stream: object
    writer: ChunkedMcapWriter
    channels: dict[str, int] = field(default_factory=dict)    # topic -> channel id
    schemas: dict[str, int] = field(default_factory=dict)     # schema name -> id
    last_ns: dict[str, int] = field(default_factory=dict)     # topic -> last log time (kept monotonic)


def is_finished(path: Path) -> bool:
    """Whether an MCAP file was closed properly (ends with the magic after its footer)."""
    try:
        with open(path, "rb") as f:
            f.seek(-len(MCAP_MAGIC), 2)
            return f.read() == MCAP_MAGIC
    except OSError:
        return False


class McapSink:
    def __init__(self, directory: Path, name_prefix: str, metadata: Callable[[int], dict[str, str]],
                 flush_s: float = 1.0, queue_max: int = 20000, retry_s: float = 10.0,
                 chunk_bytes: int = 4 * 1024 * 1024, path: Path | None = None, blocking: bool = False,
                 files: bool = True, mirror: Callable[[ChannelSpec, int, bytes], None] | None = None):
        """``metadata(file_seq)``: the ``fleetd`` record opening each file (strings only); ``path``:
        one file, never rotated; ``blocking``: `put` waits for room instead of dropping (for a run
        on a simulated clock, which has no deadline to keep); ``files`` False: no file at all (a
        live view only); ``mirror(spec, log_ns, data)``: each message's bytes also go there (the
        Foxglove live view), on this sink's thread."""
        self.directory = Path(directory)
        self.prefix = name_prefix
        self._metadata = metadata
        self.flush_s = flush_s
        self.retry_s = retry_s
        self.chunk_bytes = chunk_bytes
        self._queue: deque = deque()
        self._queue_max = queue_max
        self.fixed_path = None if path is None else Path(path)
        self.blocking = blocking
        self.files = files
        self.mirror = mirror
        self._specs: dict[str, ChannelSpec] = {}
        self._file: _File | None = None
        self._file_seq = 0
        self._next_label: str | None = None
        self._retry_at = 0.0
        self._closed_bytes = 0
        self.status = SinkStatus()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------ producer side (any thread)
    def channel(self, spec: ChannelSpec) -> str:
        """Declare a channel (once per topic; idempotent); returns the topic to `put` on."""
        self._specs.setdefault(spec.topic, spec)
        return spec.topic

    def put(self, topic: str, log_ns: int, payload: Payload, publish_ns: int | None = None, sequence: int = 0) -> None:
        """Hand a message over; ``payload`` is bytes or a function that makes them on the writer's thread."""
        while self.blocking and len(self._queue) >= self._queue_max and self._thread.is_alive():
            self._wake.set()
            time.sleep(0.002)
        if len(self._queue) >= self._queue_max:
            self.status.dropped += 1
            return
        self._queue.append((topic, log_ns, log_ns if publish_ns is None else publish_ns, sequence, payload))

    def rotate(self, label: str | None = None) -> None:
        """Close the file after what was handed over so far; what comes next goes to another
        (``label`` in its name).  The cut is at this point of the queue: handed over from one
        thread (the station's, under its lock), the tape and the decisions end exactly here.  A
        sink on one ``path`` does not rotate."""
        if self.fixed_path is not None:
            return
        self._queue.append((ROTATE, 0, 0, 0, label))
        self._wake.set()

    def close(self) -> None:
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=10.0)

    # ------------------------------------------------------------ writer side
    def _run(self) -> None:
        self._repair_leftovers()
        last_flush = time.monotonic()
        cpu0 = time.thread_time()
        while True:
            self.status.writer_cpu_s = time.thread_time() - cpu0
            stopping = self._stop.is_set()
            self._wake.wait(WAKE_S)
            self._wake.clear()
            self._drain()
            now = time.monotonic()
            if self._file is not None and stopping:
                self._finish()
            if self._file is not None and now - last_flush >= self.flush_s:
                self._flush()
                last_flush = now
            if stopping:
                return

    def _drain(self) -> None:
        queue, status, mirror, specs = self._queue, self.status, self.mirror, self._specs
        f = None
        while queue:
            topic, log_ns, pub_ns, seq, payload = queue.popleft()
            if topic is ROTATE:
                if self._file is not None:
                    self._finish()
                self._next_label = payload
                f = None
                continue
            if f is None and self.files:
                f = self._open()
            if f is None and mirror is None:
                status.dropped += 1
                continue
            if callable(payload):
                try:
                    payload = payload()
                    if type(payload) is str:      # a model's own JSON (`model_dump_json`)
                        payload = payload.encode()
                except Exception as exc:          # a message that does not encode is lost, not the file
                    status.dropped += 1
                    log.warning("recording: a message on %s was not written: %s", topic, exc)
                    continue
            if mirror is not None:
                try:
                    mirror(specs[topic], log_ns, payload)
                except Exception as exc:
                    log.warning("live view: a message on %s was not sent: %s", topic, exc)
            if f is None:
                continue
            try:
                ch = f.channels.get(topic)
                if ch is None:
                    ch = self._register(f, specs[topic])
                last = f.last_ns.get(topic, 0)
                if log_ns < last:                  # per channel, never back in time
                    log_ns = last
                f.last_ns[topic] = log_ns
                f.writer.add_message(ch, log_ns, payload, pub_ns if pub_ns > 0 else 0, seq)
                status.messages += 1
            except OSError as exc:
                self._failed(f"cannot write {f.path}: {exc}")
                f = None

    def _register(self, f: _File, spec: ChannelSpec) -> int:
        sid = f.schemas.get(spec.schema_name)
        if sid is None:
            data = spec.schema_data() if callable(spec.schema_data) else spec.schema_data
            sid = f.writer.register_schema(spec.schema_name, spec.schema_encoding, data)
            f.schemas[spec.schema_name] = sid
        ch = f.writer.register_channel(spec.topic, spec.message_encoding, sid, dict(spec.metadata))
        f.channels[spec.topic] = ch
        return ch

    def _open(self) -> _File | None:
        if self._file is not None:
            return self._file
        if time.monotonic() < self._retry_at:
            return None
        self._file_seq += 1
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        label = f"_{self._next_label}" if self._next_label else ""
        path = self.fixed_path or self.directory / f"{self.prefix}_{stamp}_{self._file_seq:03d}{label}.mcap"
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            stream = open(path, "wb")
            writer = ChunkedMcapWriter(stream, chunk_size=self.chunk_bytes)
            writer.start(profile="", library="fleetd")
            writer.add_metadata("fleetd", self._metadata(self._file_seq))
            stream.flush()
        except OSError as exc:
            self._file_seq -= 1
            self._failed(f"cannot open a recording in {self.directory}: {exc}")
            return None
        self._file = _File(path, stream, writer)
        self.status.ok, self.status.error, self.status.path = True, None, str(path)
        self.status.files += 1
        log.info("recording to %s", path)
        return self._file

    def _flush(self) -> None:
        f = self._file
        try:
            f.writer.flush()
            self.status.bytes = self._closed_bytes + f.stream.tell()
        except OSError as exc:
            self._failed(f"cannot write {f.path}: {exc}")

    def _finish(self) -> None:
        f, self._file = self._file, None
        try:
            f.writer.finish()
            self._closed_bytes += f.stream.tell()
            f.stream.close()
        except OSError as exc:
            self._failed(f"cannot finish {f.path}: {exc}")
        self.status.bytes = self._closed_bytes
        self.status.path = None

    def _failed(self, why: str) -> None:
        """Report, drop the file in hand (the next start repairs what it holds), retry later."""
        if self.status.error != why:
            log.error("recording: %s (the station goes on; retrying every %g s)", why, self.retry_s)
        self.status.ok, self.status.error, self.status.path = False, why, None
        if self._file is not None:
            try:
                self._file.stream.close()
            except OSError:
                pass
            self._file = None
        self._retry_at = time.monotonic() + self.retry_s

    def _repair_leftovers(self) -> None:
        """Files a killed process left unfinished are rewritten whole (`reading.repair`)."""
        from fleetd.recording.reading import repair

        if self.fixed_path is not None or not self.files:
            return
        try:
            leftovers = [p for p in sorted(self.directory.glob(f"{self.prefix}_*.mcap")) if not is_finished(p)]
        except OSError:
            return
        for p in leftovers:
            try:
                kept = repair(p)
                log.warning("recording: %s was left unfinished (the process was killed?); repaired, "
                            "%d messages kept", p, kept)
            except Exception as exc:
                log.error("recording: could not repair %s: %s", p, exc)
