"""Do the docs' benchmark tables still name figures the benchmark measures?
``python -m bench.docs_check [RUN.json]``

A table in README.md or docs/*.md that shows benchmark figures is preceded by a comment that
names the rows it shows: ``<!-- bench: recording/own_share recording/size -->`` (the keys
`bench.run` gives each row: "<group>/<key>").  This check compares those names with the keys of
the latest run (the newest ``runs/bench/*.json``, or the file given): a name the run does not
have, or has only as a failed row, is reported, and the check exits 1.  The values are not
compared: they move between runs, and each table says which run it quotes.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MARKER = re.compile(r"<!--\s*bench:\s*(.*?)\s*-->", re.S)


def cited(paths: list[Path]) -> dict[str, list[str]]:
    """Each cited key and where (file:line) it is cited."""
    out: dict[str, list[str]] = {}
    for p in paths:
        text = p.read_text()
        for m in MARKER.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            for key in m.group(1).split():
                out.setdefault(key, []).append(f"{p.relative_to(ROOT) if p.is_relative_to(ROOT) else p}:{line}")
    return out


def problems(run: dict, citations: dict[str, list[str]]) -> list[str]:
    measured = {r["key"] for r in run["results"] if r.get("key") and not r.get("failed")}
    failed = {r["group"]: r["failed"] for r in run["results"] if r.get("failed")}
    out = []
    for key, where in sorted(citations.items()):
        if key in measured:
            continue
        group = key.split("/", 1)[0]
        why = f"its group failed: {failed[group]}" if group in failed else "not in the run"
        out.append(f"{key} ({', '.join(where)}): {why}")
    return out


def latest_run(directory: Path) -> Path | None:
    runs = sorted(directory.glob("*.json"), key=lambda p: p.stat().st_mtime)
    return runs[-1] if runs else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", nargs="?", help="a run's JSON (default: the newest in runs/bench/)")
    ap.add_argument("--docs", nargs="*", help="the Markdown files to read (default: README.md and docs/*.md)")
    args = ap.parse_args(argv)
    run_path = Path(args.run) if args.run else latest_run(ROOT / "runs" / "bench")
    if run_path is None:
        print("bench.docs_check: no run in runs/bench/: run `make bench` first", file=sys.stderr)
        return 2
    docs = [Path(d) for d in args.docs] if args.docs is not None else [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    citations = cited(docs)
    run = json.loads(run_path.read_text())
    bad = problems(run, citations)
    ran = {r["group"] for r in run["results"]}
    print(f"{run_path}: {len(citations)} keys cited in {len(docs)} files; groups in the run: {', '.join(sorted(ran))}")
    for b in bad:
        print(f"  {b}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
