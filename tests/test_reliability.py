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

from tests.conftest import build_once, compose_cfg, tiny_run_overrides
from vlv.train import train

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[1]


def _vlv_train(root: Path, *args: str, wait: bool = True) -> subprocess.Popen | subprocess.CompletedProcess:
    env = {**os.environ, "VLV_ROOT": str(root), "WANDB_MODE": "offline", "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "vlv.train", *args, "scale=tiny", "logger=csv", "eval.workers=1"]
    if wait:
        return subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=600)
    with open(root / "train.err", "w") as err:  # read by _err_tail when an assertion fails
        return subprocess.Popen(cmd, cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=err,
                                start_new_session=True)


def _err_tail(root: Path) -> str:
    path = root / "train.err"
    return path.read_text()[-3000:] if path.is_file() else ""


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


# 120 steps (about 16 a second here): the kill lands within about 5 steps of the first checkpoint (step
# 10) on this 2-core machine, and well before the end even on a machine several times faster
KILL_STEPS = 120
KILL_ARGS = ["+experiment=strong_sup", f"model.steps={KILL_STEPS}", "model.ckpt_every=10",
             "model.num_workers=0", "stages=[learner]"]


@pytest.fixture(scope="session")
def strong_sup_upstream(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache holding every stage the killed learner needs (its V_syn data and pretrained trunk), built
    once: what the kill tests exercise is the learner's resume, and each copies this cache."""

    def build(root: Path) -> None:
        from vlv.pipeline.stages import Pipeline

        cfg = compose_cfg([*KILL_ARGS, "scale=tiny", "logger=csv", "eval.workers=1", f"paths.root={root}",
                           f"paths.output_dir={root / 'run'}"])
        run = Pipeline(cfg, root / "run")
        for need in run.stage("learner").needs(run):   # V_syn and the pretrained trunk
            run.get(need)

    return build_once(tmp_path_factory, "strong_sup_upstream", build) / ".cache"


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_killed_training_resumes_from_last_ckpt(tmp_path: Path, sig: signal.Signals,
                                                strong_sup_upstream: Path):
    import shutil

    shutil.copytree(strong_sup_upstream, tmp_path / ".cache")
    assert not (tmp_path / ".cache" / "vlv" / "learner").exists()
    steps, args = KILL_STEPS, KILL_ARGS
    proc = _vlv_train(tmp_path, *args, wait=False)
    deadline = time.time() + 300
    while not _last_ckpts(tmp_path) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert _last_ckpts(tmp_path), f"no last.ckpt; exit {proc.poll()}, stderr: {_err_tail(tmp_path)}"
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


def _tiny_metrics(root: Path) -> dict:
    """The comparable part of the metrics a tiny run wrote under `root` (tiny_run_overrides)."""
    m = json.loads((root / "run" / "metrics.json").read_text())
    return {k: m[k] for k in ("summary", "by_difficulty", "by_class", "per_episode")}


def _tiny_weights(root: Path) -> dict:
    arts = json.loads((root / "run" / "artifacts.json").read_text())
    ckpt = torch.load(Path(arts["learner"]) / "value.ckpt", map_location="cpu", weights_only=False)
    return ckpt["state_dict"]


@pytest.mark.parametrize("experiment", ["detection_seeker", "vlv_yt"])
def test_same_seed_same_config_same_metrics(tmp_path: Path, experiment: str, request: pytest.FixtureRequest):
    """Two cold caches, the same command: identical metrics (vlv_yt trains its inverse model, detector
    and Q-learner, each from scratch). The first run is the session's cold run of the experiment."""
    first = request.getfixturevalue(f"cold_{experiment}")
    train(compose_cfg(tiny_run_overrides(experiment, tmp_path)))
    results = [_tiny_metrics(r) for r in (first, tmp_path)]
    assert json.dumps(results[0], sort_keys=True) == json.dumps(results[1], sort_keys=True)


def test_a_moved_cache_is_still_a_hit(tmp_path: Path, cold_vlv_yt: Path):
    """Cache keys name inputs by their stage keys, not by paths: moving the whole root (another
    `VLV_ROOT`, a renamed checkout) reuses the V_yt data built from the walkthrough corpus. The cache
    built by the cold vlv_yt run is copied to a new root, then that root is renamed."""
    import shutil

    from vlv.pipeline.cache import stage_info
    from vlv.pipeline.stages import Pipeline

    def data_of(root: Path) -> Path:
        cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", f"paths.root={root}",
                           f"paths.output_dir={root / 'run'}", "logger=csv"])
        return Pipeline(cfg, root / "run").get("data")

    built_in = json.loads((cold_vlv_yt / "run" / "artifacts.json").read_text())["data"]
    built = stage_info(Path(built_in))
    shutil.copytree(cold_vlv_yt / ".cache", tmp_path / "a" / ".cache")
    first = data_of(tmp_path / "a")
    assert first == tmp_path / "a" / Path(built_in).relative_to(cold_vlv_yt)   # copied: a hit
    (tmp_path / "a").rename(tmp_path / "b")
    again = data_of(tmp_path / "b")
    assert again == tmp_path / "b" / first.relative_to(tmp_path / "a")     # the same key
    assert stage_info(again)["seconds"] == built["seconds"]                 # not rebuilt
    assert [p.name for p in again.parent.iterdir() if p.is_dir()] == [again.name]


def test_what_was_cached_before_does_not_change_a_learner(tmp_path: Path, cold_vlv_yt: Path):
    """A learner built after a cold start of every upstream stage (the session's cold vlv_yt run), and
    the same learner built where those stages come from the cache, have the same weights and give the
    same metrics (each build is seeded from its own key, not by what ran before it in the process)."""
    import shutil

    shutil.copytree(cold_vlv_yt / ".cache", tmp_path / "warm" / ".cache")
    cache = tmp_path / "warm" / ".cache" / "vlv"
    for stage in ("labels", "learner", "calibrate"):        # rebuilt; everything upstream is reused
        shutil.rmtree(cache / stage)
    sentinels = [d / "kept.txt" for s in ("interaction", "inverse", "detector", "data_yt") for d in
                 (cache / s).iterdir() if d.is_dir()]
    for s in sentinels:
        s.write_text("a rebuild would replace this folder")
    train(compose_cfg(tiny_run_overrides("vlv_yt", tmp_path / "warm")))
    assert all(s.is_file() for s in sentinels)                                   # reused, not rebuilt
    cold_w, warm_w = _tiny_weights(cold_vlv_yt), _tiny_weights(tmp_path / "warm")
    assert sorted(cold_w) == sorted(warm_w)
    assert all(torch.equal(cold_w[k], warm_w[k]) for k in cold_w)
    cold, warm = ({k: _tiny_metrics(r)[k] for k in ("summary", "per_episode")}
                  for r in (cold_vlv_yt, tmp_path / "warm"))
    assert json.dumps(cold, sort_keys=True) == json.dumps(warm, sort_keys=True)
