"""`bench.docs_check`: a docs table's cited benchmark keys against a run's keys (not values)."""
import json

from bench import docs_check


def _run(tmp_path, rows):
    p = tmp_path / "run.json"
    p.write_text(json.dumps({"machine": {}, "results": rows}))
    return p


def test_a_cited_key_the_run_lacks_or_failed_is_reported(tmp_path, capsys):
    doc = tmp_path / "doc.md"
    doc.write_text("# Speed\n\n<!-- bench: recording/own_share recording/size\n planning/den312d/jump_point_time -->\n"
                   "| figure | value |\n|---|---|\n| own share | 3.5 % |\n")
    run = _run(tmp_path, [
        {"group": "recording", "key": "recording/own_share", "value": 3.4},
        {"group": "recording", "key": "recording/size", "value": 4.9},
        {"group": "planning", "key": None, "failed": "the Moving AI maps are not there"},
    ])
    assert docs_check.main([str(run), "--docs", str(doc)]) == 1
    out = capsys.readouterr().out
    assert "planning/den312d/jump_point_time" in out and "its group failed: the Moving AI maps" in out
    assert "recording/own_share (" not in out and "doc.md:3" in out


def test_tables_whose_keys_the_run_has_pass_whatever_the_values(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text("<!-- bench: recording/own_share -->\n| a | 1.0 |\n")
    run = _run(tmp_path, [{"group": "recording", "key": "recording/own_share", "value": 99.0}])
    assert docs_check.main([str(run), "--docs", str(doc)]) == 0
