"""``fleetd users``: the API's users (docs/security.md).

``fleetd users [--config station.toml | --data-dir DIR] add NAME --role viewer|operator``
prints the new token once (re-adding a name replaces its token); ``list`` shows names and
roles; ``remove NAME`` revokes.  A running fleetd sees the change at its next request.
"""
from __future__ import annotations

import argparse
import sys


def main(argv: list[str]) -> int:
    from agents.config.loading import ConfigError, load_config, parse_config
    from fleetd.config import StationConfig
    from fleetd.security.api_users import ROLES, UserStore

    ap = argparse.ArgumentParser(prog="fleetd users", description="Manage the API's users and tokens.")
    where = ap.add_mutually_exclusive_group()
    where.add_argument("--config", help="the station's config: its data_dir holds the users")
    where.add_argument("--data-dir", help="the station's data_dir (default: the default config's)")
    sub = ap.add_subparsers(dest="action", required=True)
    add = sub.add_parser("add", help="make a user (or a new token for one) and print the token once")
    add.add_argument("name")
    add.add_argument("--role", required=True, choices=ROLES)
    sub.add_parser("list", help="names and roles")
    rm = sub.add_parser("remove", help="revoke a user's token")
    rm.add_argument("name")
    args = ap.parse_args(argv)
    try:
        if args.data_dir:
            data = args.data_dir
        else:
            cfg = load_config(args.config, StationConfig) if args.config else parse_config({}, StationConfig)
            data = cfg.data_path()
        store = UserStore(data)
        if args.action == "add":
            token = store.add(args.name, args.role)
            print(f"{args.name} ({args.role}): token (shown once, keep it):\n{token}\n"
                  f"use it as: Authorization: Bearer {token[:6]}...", file=sys.stderr)
            print(token)
        elif args.action == "list":
            for user in store.users():
                print(f"{user.name}\t{user.role}")
        elif not store.remove(args.name):
            print(f"fleetd users: no user {args.name!r} in {store.path}", file=sys.stderr)
            return 1
    except (ConfigError, ValueError) as exc:
        print(f"fleetd users: {exc}", file=sys.stderr)
        return 2
    return 0
