"""The stage cache: hit, invalidation by any dependency, resume after a crash, no half-written artifact
(and no empty `.partial` folder from a build that failed before writing)."""

from __future__ import annotations

from pathlib import Path

import pytest

from vlv.pipeline.cache import cached_stage, is_complete, stage_info, stage_key


def test_key_is_stable_and_order_free():
    assert stage_key({"a": 1, "b": [1, 2]}) == stage_key({"b": [1, 2], "a": 1})
    assert stage_key({"a": 1}) != stage_key({"a": 2})


def test_hit_reuses_and_changed_value_rebuilds(tmp_path: Path):
    calls: list[Path] = []

    def build(out: Path) -> None:
        calls.append(out)
        (out / "x.txt").write_text(str(len(calls)))

    a = cached_stage(tmp_path, "data", {"n": 3}, build, log=lambda s: None)
    b = cached_stage(tmp_path, "data", {"n": 3}, build, log=lambda s: None)
    assert a == b and len(calls) == 1 and (a / "x.txt").read_text() == "1"
    c = cached_stage(tmp_path, "data", {"n": 4}, build, log=lambda s: None)
    assert c != a and len(calls) == 2
    assert stage_info(c)["deps"] == {"n": 4}


def test_crash_leaves_nothing_complete_and_rerun_resumes(tmp_path: Path):
    def crashing(out: Path) -> None:
        (out / "part-1").write_text("done")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        cached_stage(tmp_path, "learner", {"s": 1}, crashing, log=lambda s: None)
    final = tmp_path / "learner" / stage_key({"s": 1})
    assert not final.exists() and not is_complete(final)

    seen = {}

    def resuming(out: Path) -> None:
        seen["had_part"] = (out / "part-1").exists()  # the partial work of the crashed run is there
        (out / "part-2").write_text("done")

    path = cached_stage(tmp_path, "learner", {"s": 1}, resuming, log=lambda s: None)
    assert seen["had_part"] and is_complete(path) and (path / "part-2").exists()


def test_a_build_that_fails_before_writing_leaves_no_partial_folder(tmp_path: Path):
    def failing(out: Path) -> None:
        raise RuntimeError("the accelerator is not there")

    with pytest.raises(RuntimeError):
        cached_stage(tmp_path, "inverse", {"s": 1}, failing, log=lambda s: None)
    assert [p.name for p in (tmp_path / "inverse").iterdir() if p.is_dir()] == []  # no empty .partial
