"""Reliability of `python -m vlv.train`: a failing sweep job does not stop the others; a killed or
interrupted training run resumes from last.ckpt and completes its steps; same seed, same metrics."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from tests.conftest import compose_cfg
from vlv.train import train

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[1]


def _vlv_train(root: Path, *args: str, wait: bool = True) -> subprocess.Popen | subprocess.CompletedProcess:
    env = {**os.environ, "VLV_ROOT": str(root), "WANDB_MODE": "offline", "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "vlv.train", *args, "scale=tiny", "logger=csv", "eval.workers=1"]
    if wait:
        return subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=600)
    return subprocess.Popen(cmd, cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def test_sweep_with_a_failing_job_runs_the_others(tmp_path: Path):
    out = _vlv_train(tmp_path, "-m", "+experiment=branching", "model.steps=30", "branching.rollouts=4",
                     "branching.videos=20,-5")
    assert out.returncode == 0, out.stderr[-3000:]
    jobs = sorted(p for p in (tmp_path / "multirun").glob("*/*/*") if (p / ".hydra").is_dir())
    assert len(jobs) == 2
    assert (jobs[0] / "metrics.json").is_file() and not (jobs[0] / "FAILED.txt").exists()
    assert "branching.videos=-5" in (jobs[1] / "FAILED.txt").read_text()
    assert "1 of 2 sweep jobs failed" in out.stderr + out.stdout


def _last_ckpts(root: Path) -> list[Path]:
    return list((root / ".cache" / "vlv" / "learner").glob("*.partial/checkpoints/last.ckpt"))


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_killed_training_resumes_from_last_ckpt(tmp_path: Path, sig: signal.Signals):
    steps = 600  # several seconds at tiny even on an idle machine: the kill lands mid-training
    args = ["+experiment=strong_sup", f"model.steps={steps}", "model.ckpt_every=10", "model.num_workers=0",
            "stages=[learner]"]
    proc = _vlv_train(tmp_path, *args, wait=False)
    deadline = time.time() + 300
    while not _last_ckpts(tmp_path) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert _last_ckpts(tmp_path), "training never wrote last.ckpt"
    time.sleep(0.2)
    assert proc.poll() is None, "training finished before it could be interrupted"
    os.killpg(proc.pid, sig)
    proc.wait(timeout=60)
    [last] = _last_ckpts(tmp_path)
    done_before = torch.load(last, map_location="cpu", weights_only=False)["global_step"]
    assert 0 < done_before < steps, "the run was stopped before it finished"
    assert not list((tmp_path / ".cache" / "vlv" / "learner").glob("*/.complete.json"))  # nothing looks done

    out = _vlv_train(tmp_path, *args)
    assert out.returncode == 0, out.stderr[-3000:]
    [final] = list((tmp_path / ".cache" / "vlv" / "learner").glob("*/value.ckpt"))
    assert (final.parent / ".complete.json").is_file()
    assert torch.load(final, map_location="cpu", weights_only=False)["global_step"] == steps


@pytest.mark.parametrize("experiment", ["detection_seeker", "vlv_yt"])
def test_same_seed_same_config_same_metrics(tmp_path: Path, experiment: str):
    """Two cold caches, the same command: identical metrics (vlv_yt trains its inverse model, detector
    and Q-learner, each from scratch)."""
    results = []
    for k in range(2):
        root = tmp_path / f"r{k}"
        cfg = compose_cfg([f"+experiment={experiment}", "scale=tiny", f"paths.root={root}",
                           f"paths.output_dir={root / 'run'}", "logger=csv", "eval.workers=1"])
        m = train(cfg)
        results.append({k: m[k] for k in ("summary", "by_difficulty", "by_class", "per_episode")})
    assert json.dumps(results[0], sort_keys=True) == json.dumps(results[1], sort_keys=True)


def test_a_moved_cache_is_still_a_hit(tmp_path: Path):
    """Cache keys name inputs by their stage keys, not by paths: moving the whole root (another
    `VLV_ROOT`, a renamed checkout) reuses the V_yt data built from the walkthrough corpus."""
    from vlv.pipeline.cache import stage_info
    from vlv.pipeline.stages import Pipeline

    def data_of(root: Path) -> Path:
        cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", f"paths.root={root}",
                           f"paths.output_dir={root / 'run'}", "logger=csv"])
        return Pipeline(cfg, root / "run").get("data")

    first = data_of(tmp_path / "a")
    built = stage_info(first)
    (tmp_path / "a").rename(tmp_path / "b")
    again = data_of(tmp_path / "b")
    assert again == tmp_path / "b" / first.relative_to(tmp_path / "a")     # the same key
    assert stage_info(again)["seconds"] == built["seconds"]                 # not rebuilt
    assert [p.name for p in again.parent.iterdir() if p.is_dir()] == [again.name]


def test_what_was_cached_before_does_not_change_a_learner(tmp_path: Path):
    """A learner built after a cold start of every upstream stage, and the same learner built where
    those stages come from the cache, have the same weights and give the same metrics (each build is
    seeded from its own key, not by what ran before it in the process)."""
    import shutil

    def run(root: Path) -> tuple[dict, dict]:
        cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", f"paths.root={root}",
                           f"paths.output_dir={root / 'run'}", "logger=csv", "eval.workers=1"])
        m = train(cfg)
        arts = json.loads((root / "run" / "artifacts.json").read_text())
        weights = torch.load(Path(arts["learner"]) / "value.ckpt", map_location="cpu",
                             weights_only=False)["state_dict"]
        return {k: m[k] for k in ("summary", "per_episode")}, weights

    cold, cold_w = run(tmp_path / "cold")
    shutil.copytree(tmp_path / "cold" / ".cache", tmp_path / "warm" / ".cache")
    cache = tmp_path / "warm" / ".cache" / "vlv"
    for stage in ("labels", "learner", "calibrate"):        # rebuilt; everything upstream is reused
        shutil.rmtree(cache / stage)
    sentinels = [d / "kept.txt" for s in ("interaction", "inverse", "detector", "data_yt") for d in
                 (cache / s).iterdir() if d.is_dir()]
    for s in sentinels:
        s.write_text("a rebuild would replace this folder")
    warm, warm_w = run(tmp_path / "warm")
    assert all(s.is_file() for s in sentinels)                                   # reused, not rebuilt
    assert sorted(cold_w) == sorted(warm_w)
    assert all(torch.equal(cold_w[k], warm_w[k]) for k in cold_w)
    assert json.dumps(cold, sort_keys=True) == json.dumps(warm, sort_keys=True)
