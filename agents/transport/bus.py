"""The Zenoh bus: sessions built from config, typed publish/subscribe, presence by liveliness.

Tests and single-machine runs use peer mode on explicit loopback endpoints with scouting
off (nothing listens beyond 127.0.0.1); deployments use ``client`` mode towards a router
on the station, or ``router`` mode on the station itself.
"""
from __future__ import annotations

import json
import logging
import threading
from typing import Callable, Generic, TypeVar

import zenoh
from agents.config.bus import BusConfig
from agents.transport.access import fleet_access_control
from agents.transport.drops import DropCounter
from agents.wire.codec import encode
from agents.wire.keys import FleetKeys
from agents.wire.messages import WireModel

log = logging.getLogger(__name__)
M = TypeVar("M", bound=WireModel)


def zenoh_config(cfg: BusConfig, router_wait_s: float | None = None) -> zenoh.Config:
    """``cfg`` as Zenoh's config; a client waits ``router_wait_s`` for its router (None: for ever)."""
    zc = zenoh.Config()
    zc.insert_json5("mode", json.dumps(cfg.mode))
    zc.insert_json5("listen/endpoints", json.dumps(list(cfg.listen)))
    zc.insert_json5("connect/endpoints", json.dumps(list(cfg.connect)))
    zc.insert_json5("scouting/multicast/enabled", json.dumps(cfg.multicast_scouting))
    zc.insert_json5("scouting/gossip/enabled", json.dumps(cfg.gossip_scouting))
    if cfg.tls is not None:
        t = cfg.tls
        zc.insert_json5("transport/link/tls", json.dumps({
            "root_ca_certificate": t.root_ca_certificate, "enable_mtls": True,
            "listen_certificate": t.certificate, "listen_private_key": t.private_key,
            "connect_certificate": t.certificate, "connect_private_key": t.private_key,
            # identity is the certificate's common name, checked by the access policy, not the host name
            "verify_name_on_connect": False}))
    if cfg.access is not None:
        zc.insert_json5("access_control", json.dumps(fleet_access_control(
            FleetKeys(cfg.fleet).root, cfg.access.robots, dict(cfg.access.certificate_names))))
    if cfg.mode == "client":
        # a board started before its station waits for the router (and reconnects when it comes back)
        wait_ms = -1 if router_wait_s is None else int(router_wait_s * 1000)
        zc.insert_json5("connect/timeout_ms", json.dumps({"client": wait_ms}))
    return zc


class Inbox(Generic[M]):
    """Messages queued by Zenoh (no Python callback per message) and decoded when drained.

    Cheaper than a callback subscription for high-rate data read once per loop tick: a
    board's agent pays per tick, not per message.  The ring keeps the newest ``capacity``
    messages; when it overflows the oldest are lost, which suits state-like data
    (odometry poses, the latest command).
    """

    def __init__(self, sub: zenoh.Subscriber, expected: type[M], drops: DropCounter):
        self._sub = sub
        self._expected = expected
        self._drops = drops

    def drain(self) -> list[tuple[str, M]]:
        out = []
        while (sample := self._sub.try_recv()) is not None:
            key = str(sample.key_expr)
            msg = self._drops.decode(key, sample.payload.to_bytes(), self._expected)
            if msg is not None:
                out.append((key, msg))
        return out


class BusOpenError(RuntimeError):
    """The Zenoh session could not be opened (e.g. a listen endpoint is already in use)."""


class Bus:
    """One Zenoh session with typed helpers.  Callbacks run on Zenoh's threads."""

    def __init__(self, cfg: BusConfig, router_wait_s: float | None = None):
        """``router_wait_s``: how long a client waits for its router at start (None: until it answers)."""
        self.cfg = cfg
        if cfg.mode == "client":
            log.info("connecting to the router at %s (waiting until it answers)", ", ".join(cfg.connect))
        try:
            self.session = zenoh.open(zenoh_config(cfg, router_wait_s))
        except zenoh.ZError as err:
            raise BusOpenError(f"cannot open the bus (bus.listen = {list(cfg.listen)}, "
                               f"bus.connect = {list(cfg.connect)}): {err}") from None
        self.drops = DropCounter()
        # Called with (key, payload, message) for every message this session puts (message None),
        # and every valid one its subscriptions decode, on the thread that then hands the message
        # to its callback: a recorder's view of the bus without subscriptions of its own.
        self.tap: Callable[[str, bytes, WireModel | None], None] | None = None
        self._publishers: dict[tuple[str, bool], zenoh.Publisher] = {}
        self._keep: list[object] = []
        self._lock = threading.Lock()

    def publish(self, key: str, msg: WireModel, reliable: bool = True) -> None:
        """Put ``msg`` on ``key``.  ``reliable`` blocks under congestion instead of dropping:
        use it for commands and events; high-rate data where the newest wins uses ``False``."""
        self.put_bytes(key, encode(msg), reliable)

    def put_bytes(self, key: str, payload: bytes, reliable: bool = True) -> None:
        with self._lock:
            pub = self._publishers.get((key, reliable))
            if pub is None:
                cc = zenoh.CongestionControl.BLOCK if reliable else zenoh.CongestionControl.DROP
                pub = self.session.declare_publisher(key, congestion_control=cc)
                self._publishers[(key, reliable)] = pub
        pub.put(payload)
        if self.tap is not None:
            self.tap(key, payload, None)

    def subscribe(self, key: str, expected: type[M], callback: Callable[[str, M], None]) -> None:
        """Call ``callback(key_expr, message)`` for each valid message; bad ones are counted in `drops`."""

        def on_sample(sample: zenoh.Sample) -> None:
            key_expr = str(sample.key_expr)
            payload = sample.payload.to_bytes()
            msg = self.drops.decode(key_expr, payload, expected)
            if msg is None:
                return
            try:
                if self.tap is not None:
                    self.tap(key_expr, payload, msg)
                callback(key_expr, msg)
            except Exception:  # a handler bug must not kill Zenoh's thread
                log.exception("handler for %s failed", key_expr)

        self._keep.append(self.session.declare_subscriber(key, on_sample))

    def inbox(self, key: str, expected: type[M], capacity: int = 64) -> "Inbox[M]":
        """A queue of messages on ``key`` that the caller drains when it is ready (see `Inbox`)."""
        sub = self.session.declare_subscriber(key, zenoh.handlers.RingChannel(capacity))
        self._keep.append(sub)
        return Inbox(sub, expected, self.drops)

    def subscribe_raw(self, key: str, callback: Callable[[str, bytes], None]) -> None:
        self._keep.append(self.session.declare_subscriber(
            key, lambda s: callback(str(s.key_expr), s.payload.to_bytes())))

    def declare_presence(self, key: str) -> zenoh.LivelinessToken:
        token = self.session.liveliness().declare_token(key)
        self._keep.append(token)
        return token

    def watch_presence(self, key: str, on_change: Callable[[str, bool], None]) -> None:
        """Call ``on_change(key_expr, alive)`` for tokens already present and each later change."""

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                on_change(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)
            except Exception:
                log.exception("presence handler for %s failed", sample.key_expr)

        self._keep.append(self.session.liveliness().declare_subscriber(key, on_sample, history=True))

    def close(self) -> None:
        self._keep.clear()
        self._publishers.clear()
        if not self.session.is_closed():
            self.session.close()
