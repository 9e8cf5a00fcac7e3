"""`bench.run`'s table: every row dated with the processor and the load, only what the run
measured, a group that cannot measure fails its row (and the run) with its reason."""
import json

from bench import run as bench_run
from bench.precondition import PreconditionFailed


def _row(figure: str, value: float) -> dict:
    return {"figure": figure, "value": value, "unit": "ms", "target": "", "reference": "ref",
            "reference_value": 2.0, "ratio": value / 2.0}


def test_only_what_ran_is_written_dated_and_a_failed_precondition_fails_the_run(tmp_path, monkeypatch):
    def not_online():
        raise PreconditionFailed("3 of 4 robots online and reported after 60 s")

    monkeypatch.setattr(bench_run, "GROUPS", {"fast": lambda: [_row("one thing", 1.0)], "stack": not_online,
                                              "other": lambda: [_row("not asked for", 5.0)]})
    assert bench_run.main(["--only", "fast", "--out", str(tmp_path)]) == 0
    [js] = tmp_path.glob("*.json")
    rows = json.loads(js.read_text())["results"]
    assert [r["figure"] for r in rows] == ["one thing"]
    assert rows[0]["cpu"] == bench_run.processor() and rows[0]["date"] and "load_1min" in rows[0]
    assert js.stem == bench_run.slug(bench_run.processor())

    assert bench_run.main(["--only", "stack", "--only", "fast", "--out", str(tmp_path)]) == 1
    rows = json.loads(js.read_text())["results"]
    assert [r["group"] for r in rows] == ["stack", "fast"]
    assert rows[0]["failed"] == "3 of 4 robots online and reported after 60 s" and rows[0]["value"] is None
    md = js.with_suffix(".md").read_text()
    assert "FAILED" in md and "not asked for" not in md


def test_results_are_untracked_unless_committed_by_flag(tmp_path, monkeypatch):
    monkeypatch.setattr(bench_run, "GROUPS", {"fast": lambda: [_row("one thing", 1.0)]})
    monkeypatch.setattr(bench_run, "UNTRACKED", tmp_path / "runs" / "bench")
    monkeypatch.setattr(bench_run, "COMMITTED", tmp_path / "bench" / "results")
    assert bench_run.main([]) == 0
    assert list((tmp_path / "runs" / "bench").glob("*.md")) and not (tmp_path / "bench").exists()
    assert bench_run.main(["--commit"]) == 0
    assert [p.name for p in (tmp_path / "bench" / "results").glob("*.md")] == \
        [bench_run.slug(bench_run.processor()) + ".md"]


def test_a_processor_model_names_one_file():
    assert bench_run.slug("AMD EPYC 7B13 64-Core Processor") == "amd-epyc-7b13-64-core-processor"
    assert bench_run.slug("  ") == "unknown-cpu"
