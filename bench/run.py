"""Run every benchmark and write the results table: ``python -m bench.run`` (``make bench``).

Each figure stands beside a reference measured in the same run, as a ratio, plus the
absolute numbers, with the machine named.  Writes ``bench/results/<machine>.md`` and
``.json``.  ``--only NAME`` runs one group.
"""
from __future__ import annotations

import argparse
import json
import platform
import socket
import time
from pathlib import Path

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


def machine() -> dict:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return {"host": socket.gethostname(), "cpu": model, "cores": os.cpu_count(),
            "python": platform.python_version(), "date": time.strftime("%Y-%m-%d %H:%M:%S")}


def to_markdown(info: dict, rows: list[dict]) -> str:
    out = [f"# fleetd benchmarks — {info['host']}", "",
           f"{info['cpu']}, {info['cores']} cores, Python {info['python']}, {info['date']}", "",
           "| group | figure | value | target | reference | reference value | ratio |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['group']} | {r['figure']} | {r['value']} {r['unit']} | {r['target']} | {r['reference']} "
                   f"| {'' if r['reference_value'] is None else r['reference_value']} "
                   f"| {'' if r['ratio'] is None else r['ratio']} |")
    return "\n".join(out) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--only", choices=sorted(GROUPS), action="append")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = ap.parse_args()
    info = machine()
    rows = []
    for name in args.only or GROUPS:
        print(f"running {name} ...", flush=True)
        for row in GROUPS[name]():
            rows.append({"group": name, **row})
            print(f"  {row['figure']}: {row['value']} {row['unit']} (ref {row['reference_value']}, ratio {row['ratio']})",
                  flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = info["host"].replace("/", "_")
    previous = out / f"{stem}.json"
    if args.only and previous.exists():   # keep the other groups' rows from the last full run
        ran = set(args.only)
        kept = [r for r in json.loads(previous.read_text())["results"] if r["group"] not in ran]
        rows = kept + rows
    (out / f"{stem}.json").write_text(json.dumps({"machine": info, "results": rows}, indent=2) + "\n")
    (out / f"{stem}.md").write_text(to_markdown(info, rows))
    print(f"wrote {out / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
