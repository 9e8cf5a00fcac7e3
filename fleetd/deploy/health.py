"""The deploy's health check, run on the deploying machine: is the machine just deployed up
and on the bus?  A board passes when its agent reports the version just installed
(`AgentInfo` on ``robot/<id>/info``, through the station's router); the station passes when
its presence (``alive/station``) shows on its own router.  Listens as the ``observer``
identity, which may send nothing.

``python -m fleetd.deploy.health --bus observer.toml (--robot ID --version V | --station) --timeout S``
exits 0 when healthy, 1 with the reason on stderr otherwise.
"""
from __future__ import annotations

import argparse
import sys
import threading
import time

from agents.config.bus import BusConfig
from agents.config.loading import ConfigError, FrozenConfig, load_config
from agents.transport.bus import Bus, BusOpenError
from agents.wire.agent_info import AgentInfo
from agents.wire.keys import FleetKeys
from agents.wire.messages import SCHEMA_VERSION


class _ProbeFile(FrozenConfig):
    bus: BusConfig


def wait_for_agent(bus: Bus, robot_id: str, version: str, timeout_s: float) -> str | None:
    """None when ``robot_id``'s agent reports ``version`` within ``timeout_s``; else why not."""
    keys = FleetKeys(bus.cfg.fleet)
    heard: list[AgentInfo] = []
    ok = threading.Event()

    def on_info(_key: str, info: AgentInfo) -> None:
        if info.robot_id == robot_id:
            heard.append(info)
            if info.version == version and info.schema_ == SCHEMA_VERSION:
                ok.set()

    bus.subscribe(keys.robot_info(robot_id), AgentInfo, on_info)
    if ok.wait(timeout_s):
        return None
    if not heard:
        return f"robot {robot_id}: its agent did not report on the bus within {timeout_s:g} s"
    last = heard[-1]
    return (f"robot {robot_id}: its agent reports fleetd {last.version} (wire schema {last.schema_}), "
            f"not {version} (schema {SCHEMA_VERSION}), after {timeout_s:g} s")


def wait_for_station(bus: Bus, timeout_s: float) -> str | None:
    keys = FleetKeys(bus.cfg.fleet)
    up = threading.Event()
    bus.watch_presence(keys.alive_station, lambda _k, alive: up.set() if alive else None)
    if up.wait(timeout_s):
        return None
    return f"the station's presence did not show on its bus within {timeout_s:g} s"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fleetd.deploy.health", description=__doc__.split("\n\n")[0])
    ap.add_argument("--bus", required=True, help="a TOML file with the observer's [bus] table")
    what = ap.add_mutually_exclusive_group(required=True)
    what.add_argument("--robot")
    what.add_argument("--station", action="store_true")
    ap.add_argument("--version", help="the version the robot's agent must report")
    ap.add_argument("--timeout", type=float, default=60.0)
    args = ap.parse_args(argv)
    if args.robot and not args.version:
        ap.error("--robot needs --version")
    started = time.monotonic()
    try:
        cfg = load_config(args.bus, _ProbeFile).bus
        bus = Bus(cfg, router_wait_s=args.timeout)
    except (ConfigError, BusOpenError) as exc:
        print(f"health check: {exc}", file=sys.stderr)
        return 1
    left = max(1.0, args.timeout - (time.monotonic() - started))
    try:
        why = wait_for_station(bus, left) if args.station else wait_for_agent(bus, args.robot, args.version, left)
    finally:
        bus.close()
    if why is not None:
        print(f"health check: {why}", file=sys.stderr)
        return 1
    print("healthy")
    return 0


if __name__ == "__main__":
    sys.exit(main())
