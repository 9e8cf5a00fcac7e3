"""``fleetd replay FILE``: a recording's inputs into a fresh station; the same decisions, or where not.

    fleetd replay FILE                        exit 0 when every decision and slot command is the same
    fleetd replay FILE --planner astar        and side by side with another planner
    fleetd replay FILE --formation column --set mission.spacing_m=3

See docs/recording.md: a replay with other options is open-loop (the robots move as recorded).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="fleetd replay", description="Replay a recording into a fresh station "
                                                                   "and compare its decisions (docs/recording.md).")
    ap.add_argument("file")
    ap.add_argument("--planner", help="replay also with this planner (e.g. astar, jump_point, dstar_lite)")
    ap.add_argument("--formation", help="replay also with this formation (mission.formation)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="replay also with a station config key set, dotted, the value JSON or a word; repeatable")
    ap.add_argument("--json", action="store_true", help="the report as JSON")
    args = ap.parse_args(argv)
    if not Path(args.file).is_file():
        print(f"fleetd replay: {args.file}: no such file", file=sys.stderr)
        return 2
    from agents.config.loading import ConfigError, parse_assignments
    from fleetd.recording.replay import replay, to_text

    try:
        overrides = parse_assignments(args.set, "--set")
    except ConfigError as exc:
        print(f"fleetd replay: {exc}", file=sys.stderr)
        return 2
    if args.planner:
        overrides["planner"] = args.planner
    if args.formation:
        overrides["mission.formation"] = args.formation

    try:
        report = replay(args.file, overrides or None)
    except (ConfigError, ValueError) as exc:
        print(f"fleetd replay: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(report, indent=2) if args.json else to_text(report), end="\n" if args.json else "")
    return 0 if report["same"] else 1
