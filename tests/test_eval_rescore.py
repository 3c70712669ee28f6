"""Rescoring a run under another SPL reference from its own per-episode records (vlv.evaluate.rescore)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vlv.evaluate.rescore import main, rescored, summary_matches
from vlv.evaluate.results import read_metrics, summarize


def _record(i: int, start: float, success: bool, path: float) -> dict:
    out = {"success": float(success), "path_length": path, "steps": 10, "failure_mode": "success"}
    # scored as the runs made before the paper's reference were: l = start - 1 m
    spl = (start - 1.0) / max(path, start - 1.0) if success else 0.0
    return {"episode": i, "house": 3, "class": "bed", "difficulty": "medium", "start_distance": start,
            "steps": 10, "oracle_stop": {**out, "spl": spl}, "policy_stop": {**out, "spl": spl}}


def test_rescore_hand_worked(tmp_path: Path) -> None:
    """Three episodes 4 m from a bed: 3 m walked (the shortest path to success), 6 m walked, a failure.
    Old reference (3 m): 1, 0.5, 0 -> 0.5. The paper's (4 m): 4/max(3,4) = 1, 4/6, 0 -> 5/9."""
    recs = [_record(0, 4.0, True, 3.0), _record(1, 4.0, True, 6.0), _record(2, 4.0, False, 9.0)]
    old = summarize(recs, 200, 0, meta={"bootstrap": 200})
    assert old["summary"]["oracle_stop"]["spl"] == pytest.approx(0.5)
    assert summary_matches(old)                        # a file without spl_reference is the legacy rule
    new = rescored(old)
    assert new["summary"]["oracle_stop"]["spl"] == pytest.approx(5 / 9)
    assert [r["oracle_stop"]["spl"] for r in new["per_episode"]] == pytest.approx([1.0, 4 / 6, 0.0])
    assert new["meta"]["spl_reference"] == "nearest_instance"
    assert new["meta"]["rescored_from"] == "success_boundary"
    assert new["meta"]["calibrated_under"] == "success_boundary"
    assert summary_matches(new) and not summary_matches({**new, "meta": old["meta"]})
    assert rescored(new, "success_boundary")["summary"]["oracle_stop"]["spl"] == pytest.approx(0.5)
    # the command: rewrite a folder, then --check it
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.json").write_text(json.dumps(old))
    assert main([str(tmp_path), "--check"]) == 0
    assert main([str(tmp_path)]) == 0
    assert read_metrics(run)["summary"]["oracle_stop"]["spl"] == pytest.approx(5 / 9)
    assert main([str(tmp_path), "--check"]) == 0
    tampered = read_metrics(run)
    tampered["summary"]["oracle_stop"]["spl"] = 0.9
    (run / "metrics.json").write_text(json.dumps(tampered))
    assert main([str(tmp_path), "--check"]) == 1
    with pytest.raises(ValueError, match="per_episode"):
        rescored({"summary": {}})


def test_committed_results_report_the_paper_spl() -> None:
    """Every committed metrics.json is scored under the paper's reference and its summary recomputes
    from its own per-episode records."""
    root = Path(__file__).resolve().parents[1] / "results"
    files = sorted(root.rglob("metrics.json"))
    assert files
    for f in files:
        m = read_metrics(f)
        if not m.get("per_episode"):
            continue
        assert m["meta"].get("spl_reference") == "nearest_instance", f
        assert summary_matches(m), f
