"""``fleetd``: the ground-station daemon (station loop + REST/WebSocket API)."""
from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import sys

from agents.config.loading import ConfigError, load_config, parse_config
from fleetd.config import StationConfig


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["map"]:
        from fleetd.cli.map import main as map_main

        return map_main(argv[1:])
    if argv[:1] == ["slam"]:
        from fleetd.cli.slam import main as slam_main

        return slam_main(argv[1:])
    if argv[:1] == ["drone-key"]:
        from fleetd.cli.drone_key import main as drone_key_main

        return drone_key_main(argv[1:])
    if argv[:1] == ["users"]:
        from fleetd.cli.users import main as users_main

        return users_main(argv[1:])
    if argv[:1] == ["bus-credentials"]:
        from fleetd.cli.bus_credentials import main as credentials_main

        return credentials_main(argv[1:])
    if argv[:1] == ["deploy"]:
        from fleetd.cli.deploy import main as deploy_main

        return deploy_main(argv[1:])
    if argv[:1] == ["record"]:
        from fleetd.cli.record import main as record_main

        return record_main(argv[1:])
    if argv[:1] == ["replay"]:
        from fleetd.cli.replay import main as replay_main

        return replay_main(argv[1:])
    if argv[:1] == ["plan"]:
        from fleetd.cli.plan import main as plan_main

        return plan_main(argv[1:])
    ap = argparse.ArgumentParser(prog="fleetd", description="Run the fleetd ground station "
                                                            "(`fleetd map --help`: tools for recorded flights; "
                                                            "`fleetd plan --help`: planning tools; "
                                                            "`fleetd record --help`: recordings; "
                                                            "`fleetd replay --help`: a recording into a fresh station; "
                                                            "`fleetd bus-credentials --help`: the bus's certificates; "
                                                            "`fleetd deploy --help`: onto the fleet's machines; "
                                                            "`fleetd users --help`: the API's users; "
                                                            "`fleetd drone-key --help`: a MAVLink signing key; "
                                                            "`fleetd slam --help`: lidar SLAM on logs).")
    ap.add_argument("--config", help="station config TOML (see docs/config.md); defaults apply without it")
    ap.add_argument("--port", type=int, help="API port (overrides api.port)")
    ap.add_argument("--record", nargs="?", const="", metavar="DIR",
                    help="record every mission (MCAP, docs/recording.md) even if the config turns it off; "
                         "in DIR if given (default: recording.dir, or <data_dir>/recordings)")
    ap.add_argument("--foxglove", nargs="?", type=int, const=8765, metavar="PORT",
                    help="also serve the live data over Foxglove's WebSocket protocol (default port 8765, "
                         "on recording.foxglove_host: loopback unless the config says otherwise)")
    ap.add_argument("--log-level", default="INFO")
    args = ap.parse_args(argv)
    logging.basicConfig(level=args.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    try:
        cfg = load_config(args.config, StationConfig) if args.config else parse_config({}, StationConfig)
    except ConfigError as exc:
        print(f"fleetd: {exc}", file=sys.stderr)
        return 2
    if args.port is not None:
        cfg = cfg.model_copy(update={"api": cfg.api.model_copy(update={"port": args.port})})
    if args.record is not None:
        rec = {"enabled": True, **({"dir": args.record} if args.record else {})}
        cfg = cfg.model_copy(update={"recording": cfg.recording.model_copy(update=rec)})
    if args.foxglove is not None:
        cfg = cfg.model_copy(update={"recording": cfg.recording.model_copy(update={"foxglove_port": args.foxglove})})

    if cfg.api.auth.enabled:
        _first_operator(cfg)

    import uvicorn

    from fleetd.api.app import create_app
    from fleetd.runtime.station_runtime import StationRuntime

    class Server(uvicorn.Server):
        async def startup(self, sockets=None):
            await super().startup(sockets)
            if self.started:       # the API listens: systemd's Type=notify unit is up
                runtime.notifier.ready(f"API on {cfg.api.host}:{cfg.api.port}")

        @contextlib.contextmanager
        def capture_signals(self):
            # uvicorn re-raises SIGTERM after its shutdown, which would kill us before the
            # station closes its bus session: take the signals ourselves instead.
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, self.handle_exit)
            yield

    from agents.runtime.shutdown import shutting_down
    from agents.transport.bus import BusOpenError

    try:
        runtime = StationRuntime(cfg)
    except BusOpenError as exc:
        print(f"fleetd: {exc}", file=sys.stderr)
        return 1
    runtime.start()
    app = create_app(runtime)
    server = Server(uvicorn.Config(app, host=cfg.api.host, port=cfg.api.port, log_level="warning"))
    logging.getLogger("fleetd").info("API on http://%s:%d/api/v1 (docs: /docs)", cfg.api.host, cfg.api.port)
    try:
        server.run()   # returns on SIGINT/SIGTERM
    finally:
        shutting_down()
        runtime.close()
    return 0


def _first_operator(cfg: StationConfig) -> None:
    """On the first start with authentication (no users yet): an ``operator`` user, its token
    printed once, on stderr, and stored hashed."""
    from fleetd.security.api_users import UserStore

    store = UserStore(cfg.data_path())
    if store.exists():
        return
    token = store.add("operator", "operator")
    print(f"fleetd: first start: made the API user 'operator'. Its token, shown this once (keep it; "
          f"`fleetd users` makes and revokes others, in {store.path}):\n{token}", file=sys.stderr, flush=True)


if __name__ == "__main__":
    sys.exit(main())
