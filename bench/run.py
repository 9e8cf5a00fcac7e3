"""Run the benchmarks and write the results table: ``python -m bench.run`` (``make bench``).

Each figure stands beside a reference measured in the same run, as a ratio, plus the
absolute numbers; every row carries the processor model, the load average over the minute
before it was taken and its date.  ``--only NAME`` runs one group (repeatable): the output
holds what this run measured and nothing else.

Results go to ``runs/bench/<processor>.md`` and ``.json`` (untracked) unless ``--commit``:
then to ``bench/results/<processor>.md`` / ``.json``, one file per processor model, to be
committed.  A group that cannot measure (a precondition failed: robots not online, data
missing) gives a row that says why, and the run exits 1.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import time
import traceback
from pathlib import Path

from bench.precondition import PreconditionFailed
from bench import (cpu, dashboard, drivers, formation, latency, mapping, planning, recording, registration, runtime_speed,
                   stream_load)

GROUPS = {
    "runtime_speed": runtime_speed.run,
    "latency": latency.run,
    "stream_rate": latency.stream_rate,
    "agent_cpu": cpu.agent_cpu,
    "fleetd_cpu": cpu.fleetd_cpu,
    "driver_cpu": drivers.driver_cpu,
    "registration": registration.run,
    "mapping": mapping.run,
    "planning": planning.run,
    "formation": formation.run,
    "stream_load": stream_load.run,
    "dashboard": dashboard.run,
    "recording": recording.run,
}
ROOT = Path(__file__).resolve().parents[1]
UNTRACKED = ROOT / "runs" / "bench"
COMMITTED = ROOT / "bench" / "results"


def processor() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def slug(model: str) -> str:
    """A processor model as a file name: "AMD EPYC 7B13" -> "amd-epyc-7b13"."""
    return re.sub(r"[^a-z0-9]+", "-", model.lower()).strip("-") or "unknown-cpu"


def machine() -> dict:
    return {"cpu": processor(), "cores": os.cpu_count(), "python": platform.python_version(),
            "date": time.strftime("%Y-%m-%d %H:%M:%S")}


def stamped(row: dict, group: str, cpu_model: str) -> dict:
    """``row`` with its group, its key as "<group>/<key>" (what docs cite, `bench.docs_check`), the
    processor, the load average (1 min) and the date it was taken."""
    key = row.get("key")
    return {"group": group, **row, "key": None if key is None else f"{group}/{key}", "cpu": cpu_model,
            "load_1min": round(os.getloadavg()[0], 2), "date": time.strftime("%Y-%m-%d %H:%M:%S")}


def failed(group: str, exc: BaseException) -> dict:
    why = str(exc) if isinstance(exc, PreconditionFailed) else f"{type(exc).__name__}: {exc}"
    return {"figure": f"{group}: FAILED — {why}", "value": None, "unit": "", "target": "", "reference": "-",
            "reference_value": None, "ratio": None, "failed": why}


def to_markdown(info: dict, rows: list[dict]) -> str:
    out = [f"# fleetd benchmarks — {info['cpu']}", "",
           f"{info['cpu']}, {info['cores']} cores, Python {info['python']}, run started {info['date']}", "",
           "| group | figure | value | target | reference | reference value | ratio | load (1 min) | date |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        value = "FAILED" if r.get("failed") else f"{r['value']} {r['unit']}"
        out.append(f"| {r['group']} | {r['figure']} | {value} | {r['target']} | {r['reference']} "
                   f"| {'' if r['reference_value'] is None else r['reference_value']} "
                   f"| {'' if r['ratio'] is None else r['ratio']} | {r['load_1min']} | {r['date']} |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", choices=sorted(GROUPS), action="append", help="run this group only (repeatable)")
    ap.add_argument("--commit", action="store_true",
                    help="write to bench/results/ (tracked, one file per processor model) instead of runs/bench/")
    ap.add_argument("--out", help="write to this directory instead")
    args = ap.parse_args(argv)
    info = machine()
    rows: list[dict] = []
    for name in args.only or GROUPS:
        print(f"running {name} ...", flush=True)
        try:
            got = GROUPS[name]()
        except Exception as exc:      # one group that cannot measure does not stop the others
            traceback.print_exc()
            got = [failed(name, exc)]
        for row in got:
            rows.append(stamped(row, name, info["cpu"]))
            if row.get("failed"):
                print(f"  FAILED: {row['failed']}", flush=True)
            else:
                print(f"  {row['figure']}: {row['value']} {row['unit']} (ref {row['reference_value']}, "
                      f"ratio {row['ratio']})", flush=True)
    out = Path(args.out) if args.out else COMMITTED if args.commit else UNTRACKED
    out.mkdir(parents=True, exist_ok=True)
    stem = slug(info["cpu"])
    (out / f"{stem}.json").write_text(json.dumps({"machine": info, "results": rows}, indent=2) + "\n")
    (out / f"{stem}.md").write_text(to_markdown(info, rows))
    print(f"wrote {out / (stem + '.md')}")
    return 1 if any(r.get("failed") for r in rows) else 0


if __name__ == "__main__":
    raise SystemExit(main())
