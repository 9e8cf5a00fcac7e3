"""``fleet-sim``: the simulated backend.

* ``fleet-sim run --scenario FILE --headless`` runs the mission in-process on a simulated
  clock and prints one JSON object of metrics as its last line (exit 0 on success, 1 on
  failure).
* ``fleet-sim run --scenario FILE`` starts the distributed stack (simulator, agents,
  fleetd with its API) as separate processes and runs the mission until Ctrl-C; with
  ``--exit-when-done`` it ends with the mission and prints the same JSON metrics line as a
  headless run (exit 0 on success, 1 on failure).
* ``fleet-sim serve --scenario FILE`` runs only the simulator process on the bus.
* ``fleet-sim list`` lists the shipped scenarios.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
import threading

from agents.config.loading import ConfigError
from agents.runtime.shutdown import on_stop_signals, shutting_down
from sim_backends.cli.localisation_table import SCENARIOS as LOCALISATION_SCENARIOS


def _cmd_run(args: argparse.Namespace) -> int:
    from sim_backends.config.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.prior is not None:
        if not args.headless:
            print("fleet-sim run: --prior is for --headless runs (set world.prior in a scenario file otherwise)",
                  file=sys.stderr)
            return 2
        scenario = scenario.model_copy(update={"world": scenario.world.model_copy(update={"prior": args.prior})})
    if args.station_set and not args.headless:
        print("fleet-sim run: --station-set is for --headless runs", file=sys.stderr)
        return 2
    stalls = None
    if args.station_stalls is not None:
        if not args.headless:
            print("fleet-sim run: --station-stalls is for --headless runs", file=sys.stderr)
            return 2
        try:
            every_s, stall_s = (float(v) for v in args.station_stalls.split(","))
            if not 0 < stall_s < every_s:
                raise ValueError
        except ValueError:
            print(f"fleet-sim run: --station-stalls {args.station_stalls!r}: give EVERY_S,STALL_S, two numbers "
                  "with 0 < STALL_S < EVERY_S (e.g. 2,0.4)", file=sys.stderr)
            return 2
        stalls = (every_s, stall_s)
    if args.record and not args.headless:
        print("fleet-sim run: --record is for --headless runs (fleetd records the distributed run's missions "
              "in its data directory: docs/recording.md)", file=sys.stderr)
        return 2
    if args.headless:
        from sim_backends.runtime.inprocess import InProcessRuntime

        from agents.config.loading import parse_assignments

        try:
            overrides = parse_assignments(args.station_set, "--station-set")
            runtime = InProcessRuntime(scenario, seed=args.seed, station_overrides=overrides, record=args.record,
                                       station_stalls=stalls)
        except ConfigError as exc:
            print(f"fleet-sim run: {exc}", file=sys.stderr)
            return 2
        metrics = runtime.run(args.time_limit)
        print(json.dumps(metrics.as_dict()))
        return 0 if metrics.success else 1
    if args.exit_when_done:
        from sim_backends.runtime.distributed_run import run_to_end

        metrics = run_to_end(args.scenario, args.run_dir, api_port=args.port, bus_port=args.bus_port, speed=args.speed,
                             time_limit_s=args.time_limit, with_drone=not args.no_drone)
        print(json.dumps(metrics.as_dict()), flush=True)
        return 0 if metrics.success else 1
    from sim_backends.runtime.launch import run_demo

    return run_demo(args.scenario, args.run_dir, args.port, args.speed, auto_start=not args.no_start,
                    bus_port=args.bus_port, with_drone=not args.no_drone)


def _signing_key(path: str | None) -> bytes | None:
    """A MAVLink 2 signing key file (32 bytes or 64 hex characters), or None without one."""
    if not path:
        return None
    from agents.drivers.mavlink_io import load_signing_key

    return load_signing_key(path)


def _cmd_serve(args: argparse.Namespace) -> int:
    from agents.config.bus import BusConfig
    from agents.transport.bus import BusOpenError
    from sim_backends.config.scenario import load_scenario
    from sim_backends.runtime.server import SimServer

    scenario = load_scenario(args.scenario)
    if args.bus_config:
        from agents.config.loading import ConfigError, load_config
        from sim_backends.config.scenario import SimBusFile

        try:
            bus = load_config(args.bus_config, SimBusFile).bus
        except ConfigError as exc:
            print(f"fleet-sim: {exc}", file=sys.stderr)
            return 2
    else:
        bus = BusConfig(fleet=args.fleet, listen=tuple(args.listen), connect=tuple(args.connect))
    try:
        key = _signing_key(args.drone_signing_key)
        rover_key = _signing_key(args.rover_signing_key)
    except (OSError, ValueError) as exc:
        print(f"fleet-sim: {exc}", file=sys.stderr)
        return 2
    rovers = {}
    for item in args.rover:
        rid, sep, url = item.partition("=")
        if not sep or not rid or not url:
            print(f"fleet-sim serve: --rover {item!r}: expected ROBOT=URL (e.g. r2=udpin:127.0.0.1:14560)", file=sys.stderr)
            return 2
        rovers[rid] = url
    try:
        server = SimServer(scenario, bus, speed_factor=args.speed, seed=args.seed, drone_mavlink=args.drone_mavlink,
                           drone_signing_key=key, hardware_dir=args.hardware_dir, rover_urls=rovers,
                           without=tuple(args.without), rover_signing_key=rover_key)
    except BusOpenError as exc:
        print(f"fleet-sim: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f"fleet-sim serve: {exc}", file=sys.stderr)
        return 2
    on_stop_signals(server.stop)
    thread = threading.Thread(target=server.run, name="sim", daemon=True)
    thread.start()
    while thread.is_alive():
        thread.join(0.2)
    shutting_down()
    server.close()
    return 0


def _cmd_drone(args: argparse.Namespace) -> int:
    from fleetd.config import OriginConfig
    from sim_backends.runtime.drone_runner import SimDrone
    from sim_backends.config.scenario import DroneSpec, load_scenario

    if args.scenario:
        scenario = load_scenario(args.scenario)
        spec, origin = scenario.drone or DroneSpec(), scenario.world.origin
    else:
        spec, origin = DroneSpec(), OriginConfig()
    if args.system_id is not None:
        spec = spec.model_copy(update={"system_id": args.system_id})
    key = _signing_key(args.signing_key)
    drone = SimDrone(spec, origin, args.mavlink, speed_factor=args.speed, signing_key=key)
    on_stop_signals(drone.stop)
    thread = drone.start()
    print(f"simulated drone on {args.mavlink} (system {spec.system_id})", flush=True)
    while thread.is_alive():
        thread.join(0.2)
    shutting_down()
    drone.close()
    return 0


def _cmd_list(_args: argparse.Namespace) -> int:
    from sim_backends.config.scenario import load_scenario, shipped_scenarios

    for path in shipped_scenarios():
        sc = load_scenario(path)
        print(f"{path.stem:20s} {sc.scenario.description}")
    return 0


def _cmd_survey_frames(args: argparse.Namespace) -> int:
    import math
    from pathlib import Path

    from sim_backends.cli.survey_frames import PoseNoise, write_survey
    from sim_backends.config.scenario import load_scenario

    sc = load_scenario(args.scenario)
    noise = PoseNoise(args.pose_noise_m, math.radians(args.yaw_noise_deg), args.alt_noise_m)
    n = write_survey(sc, Path(args.out), args.alt, args.seed, noise)
    print(f"{n} frames, poses.csv and truth.json in {args.out}")
    return 0


def _cmd_compare_localisation(args: argparse.Namespace) -> int:
    from sim_backends.cli.localisation_table import compare, print_table

    print_table(compare(tuple(args.scenarios), args.workers))
    return 0


def _cmd_match_trials(args: argparse.Namespace) -> int:
    from sim_backends.cli.match_trials import print_trials, run_trials

    print_trials(run_trials(args.worlds, args.seed))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="fleet-sim", description="The fleetd simulated backend.")
    ap.add_argument("--log-level", default="WARNING")
    sub = ap.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a scenario's mission")
    run.add_argument("--scenario", default="default", help="a scenario file, or the name of a shipped one")
    run.add_argument("--headless", action="store_true", help="in-process on a simulated clock; print metrics JSON")
    run.add_argument("--seed", type=int, help="override the scenario's seed")
    run.add_argument("--prior", choices=("none", "bounds", "full"),
                     help="override what the station is told beforehand (the scenario's world.prior; --headless)")
    run.add_argument("--station-set", action="append", default=[], metavar="KEY=VALUE",
                     help="set a station config key for a --headless run, dotted, the value JSON or a word "
                          "(e.g. mapping.tie.enabled=false); repeatable")
    run.add_argument("--record", metavar="FILE", help="record the --headless run in this MCAP file "
                                                      "(`fleetd replay FILE` replays it: docs/recording.md)")
    run.add_argument("--station-stalls", metavar="EVERY_S,STALL_S",
                     help="the station misses its ticks for the first STALL_S of every EVERY_S simulated "
                          "seconds, as an overloaded one does (--headless)")
    run.add_argument("--time-limit", type=float, help="override the scenario's time limit (simulated s)")
    run.add_argument("--speed", type=float, help="speed factor of the distributed run (default: the scenario's)")
    run.add_argument("--port", type=int, default=8080, help="fleetd API port of the distributed run")
    run.add_argument("--run-dir", default="runs/demo", help="where the distributed run writes configs and logs")
    run.add_argument("--bus-port", type=int, default=17450,
                     help="first of the consecutive loopback ports the distributed run's processes listen on")
    run.add_argument("--no-start", action="store_true", help="do not start the mission; wait for the API")
    run.add_argument("--no-drone", action="store_true", help="leave the scenario's drone out of the distributed run")
    run.add_argument("--exit-when-done", action="store_true",
                     help="the distributed run ends with its mission and prints the headless run's JSON metrics line")
    run.set_defaults(func=_cmd_run)

    serve = sub.add_parser("serve", help="run the simulator process on the bus")
    serve.add_argument("--scenario", default="default")
    serve.add_argument("--speed", type=float, help="simulated seconds per wall second")
    serve.add_argument("--seed", type=int)
    serve.add_argument("--fleet", default="default")
    serve.add_argument("--listen", nargs="*", default=["tcp/127.0.0.1:7447"])
    serve.add_argument("--connect", nargs="*", default=[])
    serve.add_argument("--drone-signing-key", help="sign the drone's MAVLink with this key (32 bytes or 64 hex characters)")
    serve.add_argument("--bus-config", help="a TOML file with a [bus] table (docs/config.md; with [bus.tls] and "
                                            "[bus.access] for a secured bus): replaces --fleet, --listen, --connect")
    serve.add_argument("--drone-mavlink", help="run the scenario's drone with its MAVLink link here "
                                                "(e.g. udpout:127.0.0.1:14550); without it the drone is not simulated")
    serve.add_argument("--hardware-dir", help="present the scenario's robots with hardware.kind = parts as their "
                                               "devices on ptys in this folder (docs/hardware.md)")
    serve.add_argument("--rover", action="append", default=[], metavar="ROBOT=URL",
                       help="present a robot with hardware.kind = mavlink_rover as an ArduPilot Rover on this MAVLink "
                            "URL (e.g. r2=udpin:127.0.0.1:14560); repeatable")
    serve.add_argument("--rover-signing-key", help="sign the rovers' MAVLink with this key")
    serve.add_argument("--without", nargs="*", default=[], metavar="ROBOT",
                       help="leave these robots out of the simulated world: real robots elsewhere in the fleet")
    serve.set_defaults(func=_cmd_serve)

    drone = sub.add_parser("drone", help="run the simulated drone alone, speaking MAVLink 2 like ArduCopter SITL")
    drone.add_argument("--mavlink", default="udpout:127.0.0.1:14550",
                       help="pymavlink URL: udpout:HOST:PORT sends to a GCS (default, like SITL), udpin:HOST:PORT listens")
    drone.add_argument("--scenario", help="take the drone and the world's origin from this scenario")
    drone.add_argument("--system-id", type=int, help="MAVLink system id (default: the scenario's, or 1)")
    drone.add_argument("--speed", type=float, default=1.0, help="simulated seconds per wall second")
    drone.add_argument("--signing-key", help="MAVLink 2 signing key file (32 bytes or 64 hex characters)")
    drone.set_defaults(func=_cmd_drone)

    frames = sub.add_parser("survey-frames", help="render a survey flight's frames into a folder "
                                                  "(JPEG + poses.csv + truth.json), e.g. for `fleetd map build`")
    frames.add_argument("--scenario", default="default")
    frames.add_argument("--out", required=True)
    frames.add_argument("--alt", type=float, default=30.0, help="survey altitude, m")
    frames.add_argument("--seed", type=int, default=0)
    frames.add_argument("--pose-noise-m", type=float, default=0.3, help="1-sigma GPS-like noise of the reported poses")
    frames.add_argument("--yaw-noise-deg", type=float, default=0.5)
    frames.add_argument("--alt-noise-m", type=float, default=0.2)
    frames.set_defaults(func=_cmd_survey_frames)

    trials = sub.add_parser("match-trials", help="map matching (S5) over random worlds with known transforms")
    trials.add_argument("--worlds", type=int, default=300)
    trials.add_argument("--seed", type=int, default=0)
    trials.set_defaults(func=_cmd_match_trials)

    loc = sub.add_parser("compare-localisation",
                         help="S11's fusion beside the EKF in the scenarios, camera fixes on and off")
    loc.add_argument("--scenarios", nargs="+", default=list(LOCALISATION_SCENARIOS))
    loc.add_argument("--workers", type=int, default=2, help="parallel processes")
    loc.set_defaults(func=_cmd_compare_localisation)

    lst = sub.add_parser("list", help="list the shipped scenarios")
    lst.set_defaults(func=_cmd_list)

    args = ap.parse_args(argv)
    logging.basicConfig(level=args.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"fleet-sim: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
