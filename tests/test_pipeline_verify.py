"""Verified artifacts: a cached stage records its files' sha256 and where it was made; a damaged artifact is
quarantined and rebuilt; `rebuild=[stage]` builds one stage afresh; checkpoints with NaN or inf are refused;
a run asking for a device the machine lacks fails at validation, before any stage folder exists."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
import torch

import vlv.pipeline.cache as cache
from tests.conftest import compose_cfg, tiny_run_overrides
from vlv.checkpoints import load_checkpoint
from vlv.config import ConfigError, rebuild_stages, validate
from vlv.fileio import file_sha256
from vlv.pipeline.cache import MARKER, MEMO, cached_stage, stage_info, stage_key, verify_artifact

FILES = {"a.bin": bytes(range(256)) * 4, "sub/b.bin": b"weights" * 100, "sub/deep/c.txt": b"labels\n"}


def _build(calls: list[Path]):
    def build(out: Path) -> None:
        calls.append(out)
        for rel, data in FILES.items():
            (out / rel).parent.mkdir(parents=True, exist_ok=True)
            (out / rel).write_bytes(data)
    return build


def _flip(path: Path, at: int = 3) -> None:
    """Change one byte of `path` in place: the same size."""
    data = bytearray(path.read_bytes())
    data[at] ^= 0xFF
    path.write_bytes(bytes(data))


def _record(path: Path) -> dict[str, dict[str, int | str]]:
    """What the marker should record of the files of FILES in `path`, computed here."""
    return {rel: {"size": len(d), "sha256": file_sha256(path / rel)} for rel, d in FILES.items()}


def _quarantined(root: Path) -> list[Path]:
    return sorted(p for p in root.iterdir() if ".quarantine-" in p.name)


def test_the_marker_records_every_file_and_the_provenance(tmp_path: Path):
    path = cached_stage(tmp_path, "data", {"n": 1}, _build([]), log=lambda s: None)
    info = stage_info(path)
    assert info["files"] == _record(path)
    assert {"cpu", "cores", "torch", "numpy", "torch_threads", "thread_env", "git_commit"} <= \
        set(info["provenance"])
    assert info["provenance"]["torch"] == torch.__version__
    assert verify_artifact(path) is None


@pytest.mark.parametrize("damage", ["flip", "flip_mtime_restored", "missing", "truncated"])
def test_a_damaged_artifact_is_quarantined_and_rebuilt(tmp_path: Path, damage: str):
    calls: list[Path] = []
    lines: list[str] = []
    path = cached_stage(tmp_path, "learner", {"s": 1}, _build(calls), log=lines.append)
    target = path / "sub" / "b.bin"
    st = target.stat()
    if damage.startswith("flip"):
        _flip(target)
        if damage == "flip_mtime_restored":  # same size and mtime: the ctime still tells
            os.utime(target, ns=(st.st_atime_ns, st.st_mtime_ns))
    elif damage == "missing":
        target.unlink()
    else:
        target.write_bytes(FILES["sub/b.bin"][:-1])
    lines.clear()
    again = cached_stage(tmp_path, "learner", {"s": 1}, _build(calls), log=lines.append)
    assert again == path and len(calls) == 2                                     # built again
    assert {rel: (again / rel).read_bytes() for rel in FILES} == FILES            # as it was
    [moved] = _quarantined(tmp_path / "learner")
    assert moved.name.startswith(f"{stage_key({'s': 1})}.quarantine-")
    assert (moved / MARKER).is_file() and (moved / "a.bin").read_bytes() == FILES["a.bin"]  # kept
    if damage != "missing":
        assert (moved / "sub" / "b.bin").read_bytes() != FILES["sub/b.bin"]
    [line] = [s for s in lines if "DAMAGED" in s]
    assert f"learner/{stage_key({'s': 1})}" in line and "sub/b.bin" in line and str(moved) in line
    # the rebuilt artifact is reused as it is
    assert cached_stage(tmp_path, "learner", {"s": 1}, _build(calls), log=lines.append) == path
    assert len(calls) == 2 and len(_quarantined(tmp_path / "learner")) == 1


def test_an_unchanged_artifact_is_not_hashed_again(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    hashed: list[str] = []

    def counting(p: str | os.PathLike[str]) -> str:
        hashed.append(Path(p).name)
        return file_sha256(p)

    monkeypatch.setattr(cache, "file_sha256", counting)
    path = cached_stage(tmp_path, "data", {"n": 1}, _build([]), log=lambda s: None)
    assert sorted(hashed) == ["a.bin", "b.bin", "c.txt"]                    # once, at completion
    memo = json.loads((path / MEMO).read_text())
    assert {rel: m[-1] for rel, m in memo.items()} == {rel: v["sha256"] for rel, v in _record(path).items()}
    hashed.clear()
    for _ in range(3):
        assert cached_stage(tmp_path, "data", {"n": 1}, _build([]), log=lambda s: None) == path
    assert hashed == []                                                     # reuses: stat only
    os.utime(path / "a.bin")                                                # touched, same bytes
    assert cached_stage(tmp_path, "data", {"n": 1}, _build([]), log=lambda s: None) == path
    assert hashed == ["a.bin"] and _quarantined(tmp_path / "data") == []   # hashed once, found intact
    assert json.loads((path / MEMO).read_text())["a.bin"][1] == (path / "a.bin").stat().st_mtime_ns
    hashed.clear()
    cached_stage(tmp_path, "data", {"n": 1}, _build([]), log=lambda s: None)
    assert hashed == []


def test_a_file_not_in_the_record_is_ignored(tmp_path: Path):
    calls: list[Path] = []
    path = cached_stage(tmp_path, "data", {"n": 1}, _build(calls), log=lambda s: None)
    (path / "notes.txt").write_text("a user's note")
    assert cached_stage(tmp_path, "data", {"n": 1}, _build(calls), log=lambda s: None) == path
    assert len(calls) == 1 and (path / "notes.txt").is_file()


def test_an_artifact_from_before_verification_is_reused_and_then_verified(tmp_path: Path):
    """A marker without `files` (written before this feature): reused as it is, its files recorded at that
    first reuse; damage after that is caught."""
    key = stage_key({"n": 1})
    legacy = tmp_path / "labels" / key
    for rel, data in FILES.items():
        (legacy / rel).parent.mkdir(parents=True, exist_ok=True)
        (legacy / rel).write_bytes(data)
    old = {"stage": "labels", "key": key, "deps": {"n": 1}, "seconds": 1.5}
    (legacy / MARKER).write_text(json.dumps(old))
    completed = (legacy / MARKER).stat().st_mtime
    calls: list[Path] = []
    lines: list[str] = []
    assert cached_stage(tmp_path, "labels", {"n": 1}, _build(calls), log=lines.append) == legacy
    assert calls == [] and lines == [f"[cache] labels: reusing {legacy}"]
    info = stage_info(legacy)
    assert {k: info[k] for k in old} == old and info["completed"] == completed
    assert info["files"] == _record(legacy)
    _flip(legacy / "sub" / "deep" / "c.txt", at=0)
    cached_stage(tmp_path, "labels", {"n": 1}, _build(calls), log=lines.append)
    assert len(calls) == 1 and len(_quarantined(tmp_path / "labels")) == 1
    assert any("DAMAGED" in s and "sub/deep/c.txt" in s for s in lines)


def test_rebuild_before_quarantines_an_older_artifact_and_keeps_a_newer_one(tmp_path: Path):
    calls: list[Path] = []
    lines: list[str] = []
    path = cached_stage(tmp_path, "learner", {"s": 1}, _build(calls), log=lines.append)
    done = stage_info(path)["completed"]
    # completed after the cut-off (e.g. by this run's prefetch process): reused
    kept = cached_stage(tmp_path, "learner", {"s": 1}, _build(calls), lines.append, rebuild_before=done - 1)
    assert kept == path
    assert len(calls) == 1
    lines.clear()
    cached_stage(tmp_path, "learner", {"s": 1}, _build(calls), lines.append, rebuild_before=done + 1)
    assert len(calls) == 2
    [moved] = _quarantined(tmp_path / "learner")
    assert any("`rebuild` asks" in s and str(moved) in s for s in lines)
    assert {rel: (path / rel).read_bytes() for rel in FILES} == FILES


def test_a_checkpoint_with_a_nan_is_refused_naming_the_tensor(tmp_path: Path):
    good = {"state_dict": {"net.0.weight": torch.ones(3, 2), "net.0.bias": torch.zeros(3)},
            "optimizer_states": [{"state": {0: {"exp_avg": torch.zeros(3, 2), "step": torch.tensor(4.0)}}}],
            "callbacks": {"ModelCheckpoint{}": {"kth_value": torch.tensor(float("inf"))}},  # Lightning's own
            "global_step": 4}
    torch.save(good, tmp_path / "good.ckpt")
    assert load_checkpoint(tmp_path / "good.ckpt")["global_step"] == 4
    bad = {**good, "state_dict": {**good["state_dict"], "net.0.bias": torch.tensor([0.0, float("nan"), 1.0])}}
    torch.save(bad, tmp_path / "bad.ckpt")
    with pytest.raises(ValueError, match=r"bad\.ckpt.*'state_dict\.net\.0\.bias'"):
        load_checkpoint(tmp_path / "bad.ckpt", "value function checkpoint")
    opt = {**good, "optimizer_states": [{"state": {0: {"exp_avg": torch.full((3, 2), -float("inf"))}}}]}
    torch.save(opt, tmp_path / "opt.ckpt")
    with pytest.raises(ValueError, match=r"'optimizer_states\.0\.state\.0\.exp_avg'"):
        load_checkpoint(tmp_path / "opt.ckpt")
    torch.save(torch.tensor([1.0, float("inf")]), tmp_path / "bare.pt")   # a bare tensor, e.g. a user's file
    with pytest.raises(ValueError, match="non-finite"):
        load_checkpoint(tmp_path / "bare.pt")


def test_rebuild_names_are_checked():
    cfg = compose_cfg(["rebuild=[learner,data]"])
    from vlv.pipeline.stages import STAGES

    assert rebuild_stages(cfg, STAGES) == ["learner", "data"]
    assert rebuild_stages(compose_cfg([]), STAGES) == []
    with pytest.raises(ConfigError, match=r"rebuild=\['learnr'\].*unknown stage\(s\) \['learnr'\]"):
        rebuild_stages(compose_cfg(["rebuild=[learnr]"]), STAGES)
    with pytest.raises(ConfigError, match="list of stage names"):
        rebuild_stages(compose_cfg(["rebuild=learner"]), STAGES)


def test_an_unknown_rebuild_stage_fails_before_anything_is_built(tmp_path: Path):
    from vlv.train import train

    with pytest.raises(ConfigError, match="learnr"):
        train(compose_cfg([*tiny_run_overrides("vlv_yt", tmp_path), "rebuild=[learnr]"]))
    assert not (tmp_path / ".cache").exists() or not any((tmp_path / ".cache" / "vlv").rglob("*.partial"))


@pytest.mark.parametrize("accelerator", ["gpu", "cuda", "mps"])
def test_an_accelerator_the_machine_lacks_fails_validation_and_leaves_nothing(tmp_path: Path,
                                                                              accelerator: str):
    if torch.cuda.is_available() or torch.backends.mps.is_available():
        pytest.skip("this machine has the accelerator")
    from vlv.train import train

    cfg = compose_cfg([*tiny_run_overrides("vlv_yt", tmp_path), f"trainer.accelerator={accelerator}"])
    with pytest.raises(ConfigError, match=f"trainer.accelerator='{accelerator}' is invalid"):
        validate(cfg)
    with pytest.raises(ConfigError, match="trainer.accelerator"):
        train(cfg)
    assert not (tmp_path / ".cache").exists()
    validate(compose_cfg([*tiny_run_overrides("vlv_yt", tmp_path), "trainer.accelerator=cpu"]))


def _artifacts(root: Path) -> dict[str, Path]:
    return {k: Path(v) for k, v in json.loads((root / "run" / "artifacts.json").read_text()).items()}


def _state(path: Path) -> dict[str, torch.Tensor]:
    return torch.load(path, map_location="cpu", weights_only=True)["state_dict"]


@pytest.mark.slow
def test_damaged_artifacts_of_a_run_are_rebuilt_to_the_same_result(tmp_path: Path, cold_vlv_yt: Path,
                                                                    caplog: pytest.LogCaptureFixture):
    """The session's cold vlv_yt cache, copied; one byte flipped in the inverse model's checkpoint, a frame
    file of the V_yt store and a label file, and `rebuild=[learner]`. The same run again quarantines
    those three and the learner, rebuilds them to the same files (the same weights for the trained ones)
    and the same metrics, and reuses every other stage untouched."""
    import logging

    from vlv.train import train

    root = tmp_path / "warm"
    shutil.copytree(cold_vlv_yt / ".cache", root / ".cache")
    cold = {k: root / p.relative_to(cold_vlv_yt)
            for k, p in _artifacts(cold_vlv_yt).items() if k != "evaluate"}
    before = {k: stage_info(p) for k, p in cold.items()}
    assert all(verify_artifact(p) is None for p in cold.values())  # what the cold run read, it left intact
    damaged = {"inverse": next(cold["inverse"].glob("*.ckpt")),
               "data": sorted((cold["data"] / "videos").glob("*.frames.npy"))[0],
               "labels": sorted(cold["labels"].rglob("*.npz"))[0]}
    for f in damaged.values():
        _flip(f, at=f.stat().st_size // 2)
    with caplog.at_level(logging.INFO, logger="vlv.pipeline"):
        train(compose_cfg([*tiny_run_overrides("vlv_yt", root), "rebuild=[learner]"]))
    lines = [r.getMessage() for r in caplog.records if r.name == "vlv.pipeline"]
    assert {r.levelname for r in caplog.records if "DAMAGED" in r.getMessage()} == {"WARNING"}
    for stage, f in damaged.items():
        [moved] = _quarantined(cold[stage].parent)
        [line] = [s for s in lines if "DAMAGED" in s and f"/{cold[stage].name}:" in s]
        assert f.relative_to(cold[stage]).as_posix() in line and str(moved) in line
        assert verify_artifact(moved) is not None and verify_artifact(cold[stage]) is None
    [moved] = _quarantined(cold["learner"].parent)
    assert any("`rebuild` asks" in s and str(moved) in s for s in lines)
    for stage, path in cold.items():
        after = stage_info(path)
        if stage in (*damaged, "learner"):
            assert after["completed"] > before[stage]["completed"]
        else:                                                          # reused: neither moved nor rebuilt
            assert after["completed"] == before[stage]["completed"] and _quarantined(path.parent) == []
    for stage in ("data", "labels"):                                   # rebuilt byte for byte
        files, was = stage_info(cold[stage])["files"], before[stage]["files"]
        assert sorted(files) == sorted(was)
        for rel in was:
            if rel in ("index.json", "manifest.json"):                 # they name the corpus folder's path
                old = (cold_vlv_yt / cold[stage].relative_to(root) / rel).read_text()
                assert (cold[stage] / rel).read_text() == old.replace(str(cold_vlv_yt), str(root))
            else:
                assert files[rel] == was[rel], rel
    for stage, name in (("inverse", damaged["inverse"].name), ("learner", "value.ckpt")):
        a, b = _state(cold_vlv_yt / cold[stage].relative_to(root) / name), _state(cold[stage] / name)
        assert sorted(a) == sorted(b) and all(torch.equal(a[k], b[k]) for k in a)
    m0, m1 = (json.loads((r / "run" / "metrics.json").read_text()) for r in (cold_vlv_yt, root))
    assert json.dumps([m0["summary"], m0["per_episode"]], sort_keys=True) == \
        json.dumps([m1["summary"], m1["per_episode"]], sort_keys=True)
