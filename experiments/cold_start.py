"""What a small piece of Python costs the first time after a pause, against its repeats:
``python experiments/cold_start.py [--samples 100]``.

An agent ticks at 25 Hz: each tick runs its code once, after 40 ms in which the machine did
other work.  This times a few operations (an empty call, ``json.loads`` of a short object, the
wire decode of a `SimClock`) as the 1st, 2nd, ... call after a pause of 0, 1, 5 and 40 ms
(asleep), and after 40 ms of spinning (awake, so the pause itself is not the cause), median
over the samples, µs.  Prints one line per operation and pause.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.wire.codec import decode, encode  # noqa: E402
from agents.wire.messages import SimClock  # noqa: E402

REPEATS = 6


def _after(pause_s: float, spin: bool, op, samples: int) -> list[float]:
    rows = []
    for _ in range(samples):
        if spin:
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < pause_s:
                pass
        elif pause_s:
            time.sleep(pause_s)
        row = []
        for _ in range(REPEATS):
            t0 = time.perf_counter_ns()
            op()
            row.append(time.perf_counter_ns() - t0)
        rows.append(row)
    return [statistics.median(r[k] for r in rows) / 1e3 for k in range(REPEATS)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100)
    args = ap.parse_args()
    text = '{"a": 1, "b": [1, 2, 3], "c": "x"}'
    raw = encode(SimClock(stamp_s=1.0, epoch=1, speed_factor=1.0))
    ops = {"empty call": lambda: None, "json.loads": lambda: json.loads(text),
           "SimClock decode": lambda: decode(raw, SimClock)}
    print(f"median µs of the 1st .. {REPEATS}th call after a pause ({args.samples} samples)")
    for name, op in ops.items():
        for pause, spin in ((0.0, False), (0.001, False), (0.005, False), (0.04, False), (0.04, True)):
            calls = _after(pause, spin, op, args.samples)
            how = "spinning" if spin else "asleep"
            print(f"{name:16s} after {1e3 * pause:4.0f} ms {how:8s}: " + " ".join(f"{c:7.2f}" for c in calls))


if __name__ == "__main__":
    main()
