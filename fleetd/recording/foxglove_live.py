"""``fleetd --foxglove [PORT]``: the recording's channels served live over Foxglove's WebSocket
protocol (`foxglove-sdk`'s server), on loopback unless ``recording.foxglove_host`` says otherwise.

The recorder's writer thread hands each message here once it has made its bytes, so the
live view costs the control loop nothing more.  The station's input tape is left out (it is
for replay, not for eyes); everything else, Foxglove's schemas and fleetd's JSON channels,
is offered to whoever connects (Foxglove: "Open connection", ``ws://127.0.0.1:8765``).
"""
from __future__ import annotations

import logging

import foxglove

from fleetd.recording.mcap_sink import ChannelSpec

log = logging.getLogger(__name__)
LIVE_ENCODINGS = {"protobuf", "json"}


class FoxgloveLive:
    def __init__(self, host: str, port: int):
        self.context = foxglove.Context()
        self.server = foxglove.start_server(name="fleetd", host=host, port=port, context=self.context)
        self.port = self.server.port
        self._channels: dict[str, foxglove.Channel] = {}
        log.info("Foxglove live view on ws://%s:%d", host, self.port)

    def log(self, spec: ChannelSpec, log_ns: int, data: bytes) -> None:
        """One message, on the sink's thread (never the control loop's)."""
        if spec.message_encoding not in LIVE_ENCODINGS or dict(spec.metadata).get("fleetd.kind") == "input":
            return
        ch = self._channels.get(spec.topic)
        if ch is None:
            raw = spec.schema_data() if callable(spec.schema_data) else spec.schema_data
            ch = foxglove.Channel(spec.topic, schema=foxglove.Schema(name=spec.schema_name,
                                                                     encoding=spec.schema_encoding, data=raw),
                                  message_encoding=spec.message_encoding, context=self.context)
            self._channels[spec.topic] = ch
        ch.log(data, log_time=log_ns)

    def close(self) -> None:
        self.server.stop()
