"""``fleetd deploy``: put fleetd on the fleet's machines over SSH (docs/deploy.md).

  fleetd deploy fleet.toml                 build, then deploy the station and every board
  fleetd deploy fleet.toml --rollback      every machine back to its previous release
  fleetd deploy fleet.toml --rotate r2     new bus credentials for r2 (its board and the station)
  fleetd deploy fleet.toml --revoke r2     r2's credentials revoked (a stolen board): the station
                                           is redeployed with a policy that names none for it
  fleetd deploy fleet.toml --prepare-only  make everything, print the ansible-playbook line

Exit status 0 when every machine is deployed and healthy; 1 when any failed, was rolled back
or was unreachable (the report says which); 2 for a bad inventory or build.
"""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    from agents.config.loading import ConfigError
    from fleetd.deploy import runner
    from fleetd.deploy.build import BuildError
    from fleetd.deploy.credentials import FleetCredentials
    from fleetd.deploy.inventory import load_inventory
    from fleetd.deploy.prepare import default_state_dir, prepare

    ap = argparse.ArgumentParser(prog="fleetd deploy", description="Deploy fleetd to the fleet's machines over SSH.")
    ap.add_argument("inventory", type=Path, help="the fleet's inventory (deploy/examples/fleet.toml)")
    ap.add_argument("--state", type=Path, help="the deploy's state: credentials, builds "
                                              "(default ~/.local/state/fleetd-deploy/FLEET)")
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--source", type=Path, help="the fleetd sources to build (default: this checkout)")
    src.add_argument("--wheel", type=Path, help="a fleetd wheel to deploy instead of building one")
    act = ap.add_mutually_exclusive_group()
    act.add_argument("--rollback", action="store_true", help="every machine back to its previous release")
    act.add_argument("--rotate", metavar="ID", help="new bus credentials for this robot id (or 'station')")
    act.add_argument("--revoke", metavar="ID", help="revoke this robot id's bus credentials (a lost or stolen board)")
    act.add_argument("--prepare-only", action="store_true", help="make everything and print the ansible-playbook line")
    ap.add_argument("--reissue", nargs="+", default=(), metavar="ID",
                    help="give a revoked robot id new credentials (its new board)")
    ap.add_argument("--limit", nargs="+", metavar="HOST", help="only these inventory hosts")
    ap.add_argument("--quiet", action="store_true", help="Ansible's output to STATE/ansible.log, only the report here")
    args = ap.parse_args(argv)
    try:
        inv = load_inventory(args.inventory)
        state = (args.state or default_state_dir(inv.fleet)).expanduser()
        creds = FleetCredentials(state / "credentials")
        limit = args.limit
        if args.rotate:
            creds.rotate(args.rotate)
            limit = [inv.station.name] + ([] if args.rotate == "station" else [inv.board(args.rotate).name])
        if args.revoke:
            generation = creds.revoke(args.revoke)
            print(f"fleetd deploy: {args.revoke}@{generation} revoked; redeploying the station with its new policy",
                  file=sys.stderr)
            limit = [inv.station.name]
        print("fleetd deploy: building the wheel and wheelhouses, issuing credentials ...", file=sys.stderr)
        prepared = prepare(inv, state, args.source, args.wheel, tuple(args.reissue), source_name=str(args.inventory))
    except (ConfigError, BuildError, ValueError) as exc:
        print(f"fleetd deploy: {exc}", file=sys.stderr)
        return 2
    for host, why in prepared.skipped.items():
        print(f"fleetd deploy: {host} left out: {why}", file=sys.stderr)
    playbook = "rollback.yml" if args.rollback else "site.yml"
    if args.prepare_only:
        print(f"fleetd {prepared.wheel.version} prepared in {state}; deploy with:\n"
              f"ANSIBLE_CONFIG={runner.PLAYBOOKS / 'ansible.cfg'} "
              f"{shlex.join(runner.command(prepared.inventory_file, playbook, limit))}")
        return 0
    report = runner.run(prepared.inventory_file, playbook, limit, quiet=args.quiet)
    if args.quiet:
        for h in report.hosts:
            print(f"{h['host']:<16} {h['status']:<12} fleetd {h['version'] or '?'}  {h['message']}")
    return 0 if report.ok else 1
