"""``fleetd replay``: a recording's inputs fed into a fresh `Station`, and its decisions compared.

The tape (`fleetd.station.input_tape`) is every call that changed the recorded station, in
order (the messages' MCAP ``sequence``), with its fleet-clock time (their ``publish_time``): robot
states and agents' builds on their bus keys, the rest on ``/fleetd/input/<kind>``; fed into a new station built from the recorded config,
epoch and version, it must take the same decisions, bit for bit: the same coordinator
transitions, plans, formations and slot assignments at the same times, and the same slot
commands.  A recording that is one of several of a session (fleetd opens a file per
mission) is replayed after the session's earlier files, found beside it.

With other station options (``--planner``, ``--formation``, any dotted key) the same inputs
go through a second station with those options, and the two are set side by side.  Such a
replay is open-loop: the robots move as they did in the recording, whatever the other
algorithm would have told them, so it shows what it decides on the same situation, not where
the group would have gone.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from agents.config.loading import parse_config, set_dotted
from fleetd.config import StationConfig
from fleetd.recording.reading import fleetd_metadata, read
from fleetd.recording.station_recorder import INPUT_PREFIX, TAPED_ON_THE_BUS
from fleetd.runtime.table_thread import run_beside
from fleetd.station import Station
from fleetd.station.input_tape import apply_input

# The decisions compared (fields that time the computer, not the decision, are left out).
DECISIONS = ("coordinator_transition", "route_planned", "plan_failed", "formation_chosen", "robots_assigned",
             "goal_reached", "turn_reform", "reform_stalled", "leader_handed_over", "group_held", "estop")
TIMING_FIELDS = {"planning_ms"}


@dataclass
class Tape:
    """A recording's inputs and what the recorded station decided and sent."""

    path: Path
    meta: dict[str, str]
    inputs: list[tuple[int, str, float, dict]]           # (sequence, kind, now, args)
    decisions: list[dict]                                  # recorded events of DECISIONS, in order
    commands: list[dict]                                   # recorded slot commands, in order
    gaps: int = 0                                          # inputs missing from the sequence
    torn: str | None = None


def load_tape(path: Path | str) -> Tape:
    rec, messages = read(path)
    inputs, decisions, commands = [], [], []
    taped = {pattern: kind for kind, pattern in TAPED_ON_THE_BUS.items()}
    for ch, m in messages:
        t = ch.topic
        if t.startswith(INPUT_PREFIX):
            inputs.append((m.sequence, t[len(INPUT_PREFIX):], m.publish_time / 1e9, json.loads(m.data)["args"]))
        elif m.sequence and ch.metadata.get("fleetd.pattern") in taped:
            inputs.append((m.sequence, taped[ch.metadata["fleetd.pattern"]], m.publish_time / 1e9,
                           {"wire": m.data}))
        elif t == "/fleetd/events":
            e = json.loads(m.data)
            if e["kind"] in DECISIONS:
                decisions.append(e)
        elif ch.metadata.get("fleetd.pattern") == "robot/*/cmd":
            commands.append(json.loads(m.data))
    inputs.sort(key=lambda i: i[0])
    seqs = [i[0] for i in inputs]
    gaps = sum(b - a - 1 for a, b in zip(seqs, seqs[1:]) if b > a + 1)
    if not rec.fleetd.get("config"):
        raise ValueError(f"{path}: not a fleetd recording (no fleetd metadata with the station's config)")
    return Tape(Path(path), rec.fleetd, inputs, decisions, commands, gaps, rec.torn)


def earlier_files(tape: Tape) -> list[Path]:
    """The files of the same session before this one, beside it, in order."""
    seq = int(tape.meta.get("file_seq", "1"))
    if seq <= 1:
        return []
    found = {}
    for p in tape.path.parent.glob("*.mcap"):
        if p == tape.path:
            continue
        try:
            m = fleetd_metadata(p)
        except OSError:
            continue
        if m.get("session") == tape.meta.get("session") and int(m.get("file_seq", "0")) < seq:
            found[int(m["file_seq"])] = p
    return [found[k] for k in sorted(found)]


def station_config(tape: Tape, overrides: dict | None = None) -> StationConfig:
    raw = json.loads(tape.meta["config"])
    if overrides:
        set_dotted(raw, dict(overrides), source=f"{tape.path.name}: replay option")
    return parse_config(raw, StationConfig, source=f"{tape.path.name}: the recorded config")


def _decision(e: dict) -> dict:
    return {"kind": e["kind"], "stamp_s": e["stamp_s"],
            "data": {k: v for k, v in e["data"].items() if k not in TIMING_FIELDS}}


def _normal(obj):
    """Tuples as lists, as they come back from JSON."""
    return json.loads(json.dumps(obj))


@dataclass
class Run:
    """One replay: the decisions and commands of the fresh station, and how its plans went."""

    config: StationConfig
    decisions: list[dict] = field(default_factory=list)
    commands: list[dict] = field(default_factory=list)
    plans: list[dict] = field(default_factory=list)
    slot_error_sum: float = 0.0
    slot_error_max: float = 0.0
    slot_error_n: int = 0
    wall_s: float = 0.0

    @property
    def slot_error_mean(self) -> float:
        return self.slot_error_sum / self.slot_error_n if self.slot_error_n else 0.0


def run(tape: Tape, cfg: StationConfig, warmup: list[Tape] = ()) -> Run:
    """Feed ``warmup``'s inputs and then ``tape``'s into a fresh station built from ``cfg``."""
    station = Station(cfg, stopwatch=time.perf_counter, epoch=int(tape.meta.get("epoch", "0")),
                      version=tape.meta.get("version", "unknown"), background_tables=run_beside)
    out = Run(cfg)
    t0 = time.perf_counter()
    for w in warmup:
        for _seq, kind, now, args in w.inputs:
            result = apply_input(station, kind, now, args)
            if kind == "step":      # a step's commands can reach the bus after its file closed
                out.commands.extend(_normal(c.model_dump(mode="json", by_alias=True)) for c in result.commands)
    seen = station.events.last_seq
    for _seq, kind, now, args in tape.inputs:
        result = apply_input(station, kind, now, args)
        if kind == "step":
            out.commands.extend(_normal(c.model_dump(mode="json", by_alias=True)) for c in result.commands)
            errs = [e for e in station.group.slot_errors.values() if e is not None and math.isfinite(e)]
            if errs and station.coordinator.state.value == "keep_formation":
                out.slot_error_sum += sum(errs) / len(errs)
                out.slot_error_max = max(out.slot_error_max, max(errs))
                out.slot_error_n += 1
        for logged in station.events.after(seen):
            seen = logged.seq
            e = logged.event
            if e.kind in DECISIONS:
                out.decisions.append(_normal({"kind": e.kind, "stamp_s": logged.stamp_s, "data": e.data()}))
                if e.kind == "route_planned":
                    out.plans.append(out.decisions[-1])
    out.wall_s = time.perf_counter() - t0
    return out


@dataclass
class Comparison:
    same: bool
    decisions: tuple[int, int]                 # recorded, replayed
    commands: tuple[int, int]                  # recorded, of them sent alike by the replay
    first_difference: dict | None = None       # {"what", "index", "recorded", "replayed"}


def compare(tape: Tape, replayed: Run) -> Comparison:
    rec = [_decision(e) for e in tape.decisions]
    rep = [_decision(e) for e in replayed.decisions]
    diff = None
    for i, (a, b) in enumerate(zip(rec, rep)):
        if a != b:
            diff = {"what": "decision", "index": i, "recorded": a, "replayed": b}
            break
    if diff is None and len(rec) != len(rep):
        i = min(len(rec), len(rep))
        diff = {"what": "decision", "index": i, "recorded": rec[i] if i < len(rec) else None,
                "replayed": rep[i] if i < len(rep) else None}
    # Slot commands by robot and number: the bus's copy of a file's last step can land in the next
    # file, so each recorded one must be the replay's of that number, wherever it was sent.
    sent = {(c["robot_id"], c["seq"]): c for c in replayed.commands}
    matched = 0
    for i, c in enumerate(tape.commands):
        again = sent.get((c["robot_id"], c["seq"]))
        if again == c:
            matched += 1
        elif diff is None:
            diff = {"what": "slot command", "index": i, "recorded": c, "replayed": again}
    return Comparison(diff is None, (len(rec), len(rep)), (len(tape.commands), matched), diff)


def replay(path: Path | str, overrides: dict | None = None) -> dict:
    """Replay ``path``; with ``overrides`` also with those options.  Returns the report (JSON-able)."""
    tape = load_tape(path)
    warmup = [load_tape(p) for p in earlier_files(tape)]
    missing = int(tape.meta.get("file_seq", "1")) - 1 - len(warmup)
    base = run(tape, station_config(tape), warmup)
    cmp = compare(tape, base)
    report = {"file": str(tape.path), "inputs": len(tape.inputs), "gaps": tape.gaps, "torn": tape.torn,
              "earlier_files": [str(w.path) for w in warmup], "earlier_files_missing": missing,
              "same": cmp.same, "decisions": {"recorded": cmp.decisions[0], "replayed": cmp.decisions[1]},
              "commands": {"recorded": cmp.commands[0], "identical": cmp.commands[1]},
              "first_difference": cmp.first_difference, "replay_wall_s": round(base.wall_s, 3),
              "kinds": _kinds(base)}
    if overrides:
        other = run(tape, station_config(tape, overrides), warmup)
        report["variant"] = {"options": overrides, "recorded": _summary(base), "variant": _summary(other),
                             "kinds": _kinds(other)}
    return report


def _kinds(r: Run) -> dict[str, int]:
    out: dict[str, int] = {}
    for d in r.decisions:
        out[d["kind"]] = out.get(d["kind"], 0) + 1
    return out


def _summary(r: Run) -> dict:
    plans = [{"stamp_s": p["stamp_s"], "planner": p["data"]["planner"], "reason": p["data"]["reason"],
              "length_m": p["data"]["length_m"], "planning_ms": p["data"]["planning_ms"],
              "expansions": p["data"]["expansions"]} for p in r.plans]
    transitions = [(d["stamp_s"], d["data"]["target"]) for d in r.decisions if d["kind"] == "coordinator_transition"]
    shapes = [d["data"]["shape"] for d in r.decisions if d["kind"] == "formation_chosen"]
    ms = [p["planning_ms"] for p in plans if p["planning_ms"] is not None]
    return {"planner": r.config.planner, "formation": r.config.mission.formation, "plans": plans,
            "plan_length_m": round(sum(p["length_m"] for p in plans), 3),
            "planning_ms_total": round(sum(ms), 3) if ms else None, "transitions": transitions, "shapes": shapes,
            "slot_error_mean_m": round(r.slot_error_mean, 4), "slot_error_max_m": round(r.slot_error_max, 4),
            "goals_reached": sum(1 for d in r.decisions if d["kind"] == "goal_reached")}


def to_text(report: dict) -> str:
    """The report as a person reads it."""
    lines = [f"{report['file']}: {report['inputs']} inputs replayed in {report['replay_wall_s']:.2f} s"]
    if report["earlier_files"]:
        lines.append(f"  after the session's {len(report['earlier_files'])} earlier file(s)")
    if report["earlier_files_missing"]:
        lines.append(f"  WARNING: {report['earlier_files_missing']} earlier file(s) of its session are not beside "
                     f"it: the replay starts from a fresh station, and may differ")
    if report["gaps"]:
        lines.append(f"  WARNING: {report['gaps']} input(s) missing from the tape (dropped when recorded)")
    if report["torn"]:
        lines.append(f"  the file ends early (unfinished: {report['torn']}); replayed up to its last chunk")
    d, c = report["decisions"], report["commands"]
    verdict = "SAME decisions" if report["same"] else "DIFFERENT decisions"
    lines.append(f"  {verdict}: {d['replayed']} decisions replayed for {d['recorded']} recorded; "
                 f"{c['identical']} of {c['recorded']} recorded slot commands identical")
    lines.append("  " + ", ".join(f"{k} {v}" for k, v in sorted(report["kinds"].items())))
    if report["first_difference"]:
        f = report["first_difference"]
        lines.append(f"  first difference at {f['what']} {f['index']}:")
        lines.append(f"    recorded: {json.dumps(f['recorded'])}")
        lines.append(f"    replayed: {json.dumps(f['replayed'])}")
    v = report.get("variant")
    if v:
        a, b = v["recorded"], v["variant"]
        opts = ", ".join(f"{k}={val}" for k, val in v["options"].items())
        lines.append(f"\n  side by side: replayed with the recorded options | with {opts}")
        rows = [("planner", a["planner"], b["planner"]), ("formation", a["formation"], b["formation"]),
                ("plans", len(a["plans"]), len(b["plans"])),
                ("route length (sum of plans, m)", a["plan_length_m"], b["plan_length_m"]),
                ("planning time (sum, ms)", a["planning_ms_total"], b["planning_ms_total"]),
                ("transitions", len(a["transitions"]), len(b["transitions"])),
                ("goals reached", a["goals_reached"], b["goals_reached"]),
                ("shapes taken", " ".join(a["shapes"]) or "-", " ".join(b["shapes"]) or "-"),
                ("slot error mean (m)", a["slot_error_mean_m"], b["slot_error_mean_m"]),
                ("slot error max (m)", a["slot_error_max_m"], b["slot_error_max_m"])]
        w = max(len(r[0]) for r in rows)
        for name, x, y in rows:
            lines.append(f"  {name:<{w}}  {x!s:>14} | {y!s:<14}")
        lines.append("  plans:")
        for i in range(max(len(a["plans"]), len(b["plans"]))):
            pa = a["plans"][i] if i < len(a["plans"]) else None
            pb = b["plans"][i] if i < len(b["plans"]) else None
            lines.append(f"    {i + 1:>3}  {_plan(pa):<46} | {_plan(pb)}")
        lines.append("  transitions:")
        for i in range(max(len(a["transitions"]), len(b["transitions"]))):
            ta = a["transitions"][i] if i < len(a["transitions"]) else None
            tb = b["transitions"][i] if i < len(b["transitions"]) else None
            lines.append(f"    {_tr(ta):<30} | {_tr(tb)}")
    return "\n".join(lines) + "\n"


def _plan(p: dict | None) -> str:
    if p is None:
        return "-"
    ms = "" if p["planning_ms"] is None else f" {p['planning_ms']:.1f} ms"
    exp = "" if p["expansions"] is None else f" {p['expansions']} exp"
    return f"t={p['stamp_s']:.2f} {p['length_m']:.2f} m{ms}{exp} ({p['reason']})"


def _tr(t) -> str:
    return "-" if t is None else f"t={t[0]:.2f} -> {t[1]}"
