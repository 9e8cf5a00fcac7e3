"""``fleetd record``: what is in a recording, its messages as CSV or JSON lines, and repair.

    fleetd record info FILE...            channels, counts, time range, duration, size
    fleetd record export FILE --topic T --format csv|jsonl [--out OUT]
    fleetd record repair FILE...          rewrite a file a killed fleetd left unfinished
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="fleetd record", description="Recordings (docs/recording.md).")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="channels, message counts, time range, duration and size")
    p.add_argument("files", nargs="+")
    p.add_argument("--json", action="store_true", help="as JSON")
    p = sub.add_parser("export", help="messages of some topics as CSV or JSON lines")
    p.add_argument("file")
    p.add_argument("--topic", action="append", default=[], help="a topic (repeatable; none: every topic)")
    p.add_argument("--format", choices=("csv", "jsonl"), default="jsonl")
    p.add_argument("--out", help="the output file (default: standard output)")
    p = sub.add_parser("repair", help="rewrite an unfinished file whole (the index, the footer)")
    p.add_argument("files", nargs="+")
    args = ap.parse_args(argv)

    from fleetd.recording import reading

    for f in getattr(args, "files", None) or [args.file]:
        if not Path(f).is_file():
            print(f"fleetd record: {f}: no such file", file=sys.stderr)
            return 2
    try:
        if args.command == "info":
            rows = [reading.info(f) for f in args.files]
            print(json.dumps(rows, indent=2) if args.json else reading.to_text(rows), end="" if not args.json else "\n")
        elif args.command == "export":
            out = open(args.out, "w", newline="") if args.out else sys.stdout
            try:
                n = reading.export(args.file, args.topic, args.format, out)
            finally:
                if args.out:
                    out.close()
            print(f"fleetd record: {n} message(s) exported", file=sys.stderr)
            if n == 0 and args.topic:
                known = sorted(c["topic"] for c in reading.info(args.file)["channels"])
                print(f"fleetd record: no messages on {', '.join(args.topic)}; topics: {', '.join(known)}",
                      file=sys.stderr)
                return 1
        else:
            for f in args.files:
                print(f"{f}: {reading.repair(f)} messages kept")
    except ValueError as exc:
        print(f"fleetd record: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:           # the reader (| head) has had enough
        sys.stderr.close()
        return 0
    return 0
