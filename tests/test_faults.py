"""Real faults and hostile files: a crafted checkpoint is refused without running its code, a failing or
killed evaluation worker and a held cache lock each give a clear error in seconds, and an evaluation
killed part way is rerun to the result of an uninterrupted run."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from functools import partial
from pathlib import Path

import pytest
import torch

from tests.conftest import nav
from vlv.checkpoints import UnsafeCheckpointError
from vlv.evaluate import HouseWorlds, evaluate
from vlv.evaluate.loop import EvaluationWorkerError
from vlv.nav.factory import AgentFactory
from vlv.pipeline.cache import CacheLockTimeout, read_holder, stage_lock
from vlv.sim.agent import Pose
from vlv.sim.classes import class_index
from vlv.sim.episodes import make_episode
from vlv.sim.fixtures import two_room_house
from vlv.sim.world import World

REPO = Path(__file__).resolve().parents[1]
NAV = nav(l1=1, l2=1, l3=1)


class _WritesMarker:
    """Unpickling this calls `open(marker, "w")`: the file appears iff code from the checkpoint ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def _crafted(tmp_path: Path, name: str, **fields) -> tuple[Path, Path]:
    marker = tmp_path / f"{name}.ran"
    path = tmp_path / name
    torch.save({"state_dict": {}, "hyper_parameters": _WritesMarker(marker), **fields}, path)
    return path, marker


@pytest.mark.timeout(60)
def test_a_crafted_checkpoint_is_refused_by_every_loader(tmp_path: Path):
    from vlv.labels.detector import load_detector
    from vlv.labels.inverse import load_inverse
    from vlv.labels.trunk import load_trunk_weights
    from vlv.learn.bc import load_bc_policy
    from vlv.learn.nets import make_trunk
    from vlv.learn.value_fn import load_value_function
    from vlv.rl.bc_init import load_bc_state

    loaders = {
        "value.ckpt": load_value_function,
        "bc.ckpt": load_bc_policy,
        "bc_init.ckpt": load_bc_state,
        "trunk.pt": partial(load_trunk_weights, make_trunk("paper", 8)),
    }
    for name, load in loaders.items():
        path, marker = _crafted(tmp_path, name, vlv_learner="bc" if "bc" in name else "dqn")
        with pytest.raises(UnsafeCheckpointError, match=f"refusing to load .*{name}.*GLOBAL io.open"):
            load(path)
        assert not marker.exists(), name
    for name, load in {"inverse.ckpt": load_inverse, "detector.ckpt": load_detector}.items():
        path, marker = _crafted(tmp_path, name)
        with pytest.raises(ValueError, match="io.open"):  # Lightning's loader, weights_only=True
            load(path)
        assert not marker.exists(), name


@pytest.mark.timeout(60)
def test_a_ppo_zip_without_our_recorded_sha256_is_not_opened(tmp_path: Path):
    import zipfile

    from vlv.rl.agent import load_ppo

    model = tmp_path / "learner" / "ppo.zip"
    model.parent.mkdir()
    with zipfile.ZipFile(model, "w") as z:
        z.writestr("data", "{}")
    with pytest.raises(UnsafeCheckpointError, match="no sha256 recorded"):
        load_ppo(model.parent)
    (model.parent / "ppo.json").write_text(json.dumps({"sha256": "0" * 64}))  # tampered after save
    with pytest.raises(UnsafeCheckpointError, match="is not the 000000"):
        load_ppo(model)


def _episodes(n: int) -> tuple[list, HouseWorlds]:
    toilet, bed = class_index("toilet"), class_index("bed")
    with World(two_room_house(), img_size=48) as w:
        eps = [make_episode(0, 0, "test", Pose(1.0 + 0.2 * (i % 4), 1.0, 0.5 * i), c,
                            w.grid.distance_to_class(1.0 + 0.2 * (i % 4), 1.0, c))
               for i, c in enumerate([toilet, bed] * (n // 2))]
    return eps, HouseWorlds(img_size=48, houses={0: two_room_house()})


@pytest.mark.timeout(60)
def test_a_bad_checkpoint_in_the_workers_raises_naming_it(tmp_path: Path):
    path, marker = _crafted(tmp_path, "value.ckpt", vlv_learner="dqn")
    eps, worlds = _episodes(4)
    factory = AgentFactory(NAV, str(path), "true", None)
    t0 = time.monotonic()
    with pytest.raises(EvaluationWorkerError, match=r"could not build its agent: AgentFactory\(.*value.ckpt"):
        evaluate(factory, eps, worlds, workers=2, out_dir=tmp_path / "eval", max_steps=20, bootstrap=10)
    assert time.monotonic() - t0 < 60
    assert not marker.exists()
    assert not (tmp_path / "eval" / "metrics.json").exists()


def _kill_first_worker(delay_s: float, killed: list[int], before: set[int]) -> None:
    deadline = time.monotonic() + 50
    while time.monotonic() < deadline:
        children = [p for p in mp.active_children() if p.pid and p.pid not in before]
        if children:
            time.sleep(delay_s)
            os.kill(children[0].pid, signal.SIGKILL)
            killed.append(children[0].pid)
            return
        time.sleep(0.05)


@pytest.mark.timeout(60)
def test_a_killed_worker_raises_within_seconds(tmp_path: Path):
    from vlv.nav.agents import HierarchicalAgent
    from vlv.nav.oracle_values import OracleValueFunction, TrueDetector

    eps, worlds = _episodes(40)
    factory = partial(HierarchicalAgent, OracleValueFunction(), TrueDetector(), NAV, None)
    killed: list[int] = []
    before = {p.pid for p in mp.active_children()}
    killer = threading.Thread(target=_kill_first_worker, args=(3.0, killed, before), daemon=True)
    killer.start()
    t0 = time.monotonic()
    with pytest.raises(EvaluationWorkerError, match=r"an evaluation worker died .* of 40 episodes"):
        evaluate(factory, eps, worlds, workers=2, out_dir=tmp_path / "eval", max_steps=60, bootstrap=10)
    assert killed and time.monotonic() - t0 < 60


_HOLD = """
import os, sys, time
from pathlib import Path
from vlv.pipeline.cache import stage_lock
with stage_lock(Path(sys.argv[1]), "learner/abc"):
    print("held", flush=True)
    if sys.argv[2] == "leave-child":   # a child inherits the locked descriptor, then the holder dies
        if os.fork() == 0:
            time.sleep(120)
            os._exit(0)
        os._exit(0)
    time.sleep(120)
"""


def _holder(lock: Path, mode: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, str(lock), mode], env=env, stdout=subprocess.PIPE,
                            text=True, start_new_session=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


@pytest.mark.timeout(60)
def test_a_held_cache_lock_times_out_naming_its_holder(tmp_path: Path):
    lock = tmp_path / "abc.lock"
    proc = _holder(lock, "hold")
    try:
        t0 = time.monotonic()
        expected = f"held by pid {proc.pid} on host .* \\(building learner/abc"
        with pytest.raises(CacheLockTimeout, match=expected), stage_lock(lock, "learner/abc", timeout_s=2):
            pass
        assert time.monotonic() - t0 < 10
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


@pytest.mark.timeout(60)
def test_a_lock_left_by_a_dead_holder_is_broken(tmp_path: Path):
    lock = tmp_path / "abc.lock"
    proc = _holder(lock, "leave-child")
    proc.wait(timeout=10)
    try:
        assert read_holder(lock)["pid"] == proc.pid             # the record of a process that is gone
        with stage_lock(lock, "learner/abc", timeout_s=30):
            assert read_holder(lock)["pid"] == os.getpid()
        assert read_holder(lock) is None
    finally:
        os.killpg(proc.pid, signal.SIGKILL)                      # the leftover child


# ----------------------------------------------------------------- a run killed while it evaluates
def _train_cmd(root: Path, run: Path) -> tuple[list[str], dict[str, str]]:
    env = {**os.environ, "VLV_ROOT": str(root), "WANDB_MODE": "offline", "PYTHONUNBUFFERED": "1",
           "PYTHONPATH": str(REPO / "src")}
    cmd = [sys.executable, "-m", "vlv.train", "+experiment=detection_seeker", "scale=tiny", "logger=csv",
           "eval.workers=2", "eval.pictures=0", f"paths.root={root}",
           f"paths.output_dir={run}"]
    return cmd, env


def _result(run: Path) -> dict:
    m = json.loads((run / "metrics.json").read_text())
    return {k: m[k] for k in ("summary", "by_difficulty", "by_class", "per_episode")}


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_sigkill_during_evaluation_then_rerun_gives_the_uninterrupted_result(tmp_path: Path,
                                                                           cold_detection_seeker: Path):
    root = tmp_path / "root"
    # the session's cold run, uninterrupted and on one worker: its detector and calibration are hits here
    # (the calibration's key holds no worker count), so the killed run goes straight to evaluation
    shutil.copytree(cold_detection_seeker / ".cache", root / ".cache")
    whole = _result(cold_detection_seeker / "run")

    run = tmp_path / "killed"
    run.mkdir()
    (run / "metrics.json").write_text(json.dumps({"summary": "a stale result of an earlier run"}))
    cmd, env = _train_cmd(root, run)
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    for line in proc.stderr:
        if "evaluate (both stop)" in line:   # the episode bar: workers are running episodes
            break
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (run / "metrics.json").exists()           # neither the stale result nor a partial one

    again = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=500)
    assert again.returncode == 0, again.stderr[-3000:]
    assert json.dumps(_result(run), sort_keys=True) == json.dumps(whole, sort_keys=True)
    calibrations = [d.name for d in (root / ".cache" / "vlv" / "calibrate").iterdir() if d.is_dir()]
    assert len(calibrations) == 1                                       # the cold run's, reused


def test_a_run_that_evaluates_nothing_returns_no_stale_metrics(tmp_path: Path):
    from tests.conftest import compose_cfg
    from vlv.train import train

    run = tmp_path / "run"
    run.mkdir()
    stale = {"summary": {"oracle_stop": {"spl": 0.99}}}
    (run / "metrics.json").write_text(json.dumps(stale))
    cfg = compose_cfg(["scale=tiny", "stages=[]", f"paths.root={tmp_path}", f"paths.output_dir={run}",
                       "logger=csv"])
    assert train(cfg) == {}
    assert not (run / "metrics.json").exists()
    assert json.loads((run / "metrics.previous.json").read_text()) == stale   # kept, but not as a result
    assert (run / "resolved_config.yaml").is_file() and json.loads((run / "artifacts.json").read_text()) == {}


def test_the_texture_cache_is_private_to_the_user(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    from vlv.sim.scene import _texture_png, texture_cache_dir

    monkeypatch.delenv("VLV_TEXTURE_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert texture_cache_dir() == tmp_path / "cache" / "vlv" / "textures"
    png = _texture_png("wood", (0.6, 0.4, 0.2, 1.0), 3)
    assert png.parent == texture_cache_dir() and png.stat().st_size > 0
    assert png.parent.stat().st_mode & 0o777 == 0o700
    assert [p.name for p in png.parent.iterdir()] == [png.name]          # no temporary file left behind
    if os.getuid() == 0:  # only root can make a folder that belongs to someone else
        theirs = tmp_path / "theirs"
        theirs.mkdir()
        os.chown(theirs, 12345, 12345)
        monkeypatch.setenv("VLV_TEXTURE_CACHE", str(theirs))
        with pytest.raises(PermissionError, match="belongs to another user"):
            _texture_png("wood", (0.6, 0.4, 0.2, 1.0), 4)


@pytest.mark.parametrize("model", ["dqn", "td0", "mc", "strong", "strong_vlv", "bc"])
def test_every_learner_checkpoint_is_plain_data(tmp_path: Path, model: str):
    """What a learner's checkpoint holds besides tensors (its hyper-parameters, as Lightning saves them)
    loads with weights_only=True, so no checkpoint of ours needs unpickling beyond plain types."""
    from omegaconf import OmegaConf

    from tests.conftest import compose_cfg
    from vlv.checkpoints import load_checkpoint
    from vlv.learn.fit import build_learner

    cfg = compose_cfg([f"model={model}", "scale=tiny"])
    learner = build_learner(OmegaConf.to_container(cfg.model, resolve=True), image_size=32)
    torch.save({"hyper_parameters": dict(learner.hparams), "state_dict": learner.state_dict(),
                "vlv_learner": model}, tmp_path / "x.ckpt")
    back = load_checkpoint(tmp_path / "x.ckpt")
    assert back["hyper_parameters"] == dict(learner.hparams)
