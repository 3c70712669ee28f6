"""Shared test helpers: compose the project's Hydra config the way `python -m vlv.train` does."""

from __future__ import annotations

import dataclasses
import json
import logging
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from vlv.compare.rows import register_resolvers
from vlv.data.store import FrameStore
from vlv.nav.params import NavParams

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")

os.environ.setdefault("WANDB_MODE", "offline")
os.environ.setdefault("WANDB_SILENT", "true")
# Every process a test starts (`vlv.train` subprocesses, their evaluation and DataLoader workers) inherits
# one OpenMP thread, as the tests themselves run (one_torch_thread): beside the other xdist worker, a
# 2-thread training process on 2 cores ran about 8x slower (threads spinning for a descheduled partner).
os.environ.setdefault("OMP_NUM_THREADS", "1")

register_resolvers()  # the sweeps list their rows through ${vlv_table:...}, as under vlv.train

# torch imports dynamo (and with it triton) lazily, at the first optimiser built; when that comes after
# pybullet's EGL plugin was loaded in the same process (tests/test_sim_world.py), triton's import
# segfaults. Imported here, before any test, it is already loaded whichever order the tests run in.
import torch._dynamo  # noqa: E402,F401

# The files whose tests take longest (`make test` prints the slowest), slowest first: they start first,
# so the two xdist workers of `make test` finish close together instead of one waiting on a long tail.
SLOW_FIRST = ("test_reliability", "test_experiments_e2e", "test_learn_dqn", "test_rl_ppo",
              "test_rl_experiments", "test_studies_branching", "test_tracking")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Slow files first (a stable sort: each file's tests stay together and in order), and under
    `--dist loadgroup` the tests of a file that share a module-scoped fixture on one worker, so what the
    fixture builds is built once."""
    rank = {name: i for i, name in enumerate(SLOW_FIRST)}

    def module_name(item: pytest.Item) -> str:
        mod = getattr(item, "module", None)
        return mod.__name__.rsplit(".", 1)[-1] if mod is not None else ""

    items.sort(key=lambda item: rank.get(module_name(item), len(rank)))
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is not None and any(defs and defs[-1].scope == "module"
                                    for defs in info.name2fixturedefs.values()):
            item.add_marker(pytest.mark.xdist_group(module_name(item)))


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Tests run their tiny nets on one torch thread (restored after): on a 2-core machine shared with
    DataLoader workers and environment processes, two intra-op threads ran them up to 10x slower."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    logging.getLogger("lightning.pytorch").setLevel(logging.WARNING)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="session")
def houses():
    """Fifty generated houses (seeds 0..49), shared by the house-generator test modules."""
    from vlv.sim.generate import generate_house

    return [generate_house(s) for s in range(50)]


def compose_cfg(overrides: list[str], config_name: str = "train") -> DictConfig:
    """The composed (unresolved) config for the given command-line overrides."""
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name=config_name, overrides=overrides)


def saved_run(folder: Path, overrides: list[str]) -> Path:
    """`folder` as a run folder holding only the resolved config of `overrides` (`resolved_config.yaml`, as
    vlv.train writes it): what the commands that read a run's config need."""
    folder.mkdir(parents=True)
    OmegaConf.save(compose_cfg(overrides), folder / "resolved_config.yaml", resolve=True)
    return folder


def nav(**changes: float) -> NavParams:
    """The navigation settings of conf/nav/vlv.yaml with `changes` (e.g. the weights l1, l2, l3)."""
    return dataclasses.replace(instantiate(compose_cfg(["nav=vlv"]).nav), **changes)


@pytest.fixture
def tiny_cfg(tmp_path: Path):
    """A factory of scale=tiny configs whose cache and outputs live in the test's temp folder."""

    def make(*overrides: str) -> DictConfig:
        return compose_cfg(
            [
                "scale=tiny",
                f"paths.root={tmp_path}",
                f"paths.output_dir={tmp_path / 'run'}",
                "logger=csv",
                *overrides,
            ]
        )

    return make


def shared_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder every pytest-xdist worker of this session sees (the workers' temp roots share a parent)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def build_once(tmp_path_factory: pytest.TempPathFactory, name: str, build: Callable[[Path], None]) -> Path:
    """`<shared>/<name>`, filled by `build(folder)` exactly once per session: the first worker to ask
    builds it under a file lock, the others wait for it and reuse it. Readers must not write into it."""
    from filelock import FileLock

    folder = shared_dir(tmp_path_factory) / name
    with FileLock(str(folder) + ".lock"):
        if not (folder / ".built").is_file():
            folder.mkdir(parents=True, exist_ok=True)
            import torch

            n = torch.get_num_threads()
            torch.set_num_threads(1)  # as every test runs (one_torch_thread): same-seed comparisons hold
            try:
                build(folder)
            finally:
                torch.set_num_threads(n)
            (folder / ".built").write_text("")
    return folder


def tiny_run_overrides(experiment: str, root: Path, run: Path | None = None, pictures: int = 0) -> list[str]:
    """The overrides of a scale=tiny run of `experiment` with its cache under `root`, output in `run`
    (default root/run). No episode pictures by default (a few seconds a run): the end-to-end rows draw one,
    test_eval_stage checks them."""
    return [f"+experiment={experiment}", "scale=tiny", f"paths.root={root}",
            f"paths.output_dir={run if run is not None else root / 'run'}", "logger=csv", "eval.workers=1",
            "trainer.enable_progress_bar=false", f"eval.pictures={pictures}"]


def cold_run(tmp_path_factory: pytest.TempPathFactory, experiment: str) -> Path:
    """The root of one `experiment` run at scale=tiny from an empty cache (`tiny_run_overrides`), made
    once per session and shared by the tests that need a cold run of it. Under `<root>/run` are what
    the run wrote (metrics.json, artifacts.json, ...) and `returned.json`, the metrics `train` returned.
    Read it or copy it; never write into it."""

    def build(root: Path) -> None:
        from vlv.train import train

        metrics = train(compose_cfg(tiny_run_overrides(experiment, root)))
        (root / "run" / "returned.json").write_text(json.dumps(metrics))

    return build_once(tmp_path_factory, f"cold_{experiment}", build)


@pytest.fixture(scope="session")
def cold_vlv_yt(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`cold_run` of vlv_yt: every stage (inverse model, detector, Q-learner) built from scratch."""
    return cold_run(tmp_path_factory, "vlv_yt")


@pytest.fixture(scope="session")
def cold_detection_seeker(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`cold_run` of detection_seeker."""
    return cold_run(tmp_path_factory, "detection_seeker")


@pytest.fixture(scope="module")
def store_and_labels(tmp_path_factory):
    """A 4-view frame store of 3 random 12-frame videos with steps_next ground truth, and label files
    whose rewards mark frames 6-7 for class 1: what the learner-stage tests train every learner on."""
    root = tmp_path_factory.mktemp("store_and_labels")
    rng = np.random.default_rng(0)
    store = FrameStore.create(root / "store", source="syn", image_size=16, views=4)
    labels = root / "labels"
    labels.mkdir()
    for v in range(3):
        t = 12
        dist = rng.uniform(0.5, 4.0, (t, 5)).astype(np.float32)
        meta = {"dist": dist, "dist_next": np.repeat(dist[:, None], 3, 1),
                "steps_next": np.repeat(np.ceil((dist[:, None] - 1.0).clip(0) / 0.25), 3, 1),
                "action": rng.integers(0, 3, t - 1).astype(np.int8)}
        store.write_video(f"v{v}", rng.integers(0, 256, (t, 4, 16, 16, 3), dtype=np.uint8), meta)
        reward = np.zeros((t, 5), np.float32)
        reward[6:8, 1] = 1
        np.savez(labels / f"v{v}.npz", action=rng.integers(0, 3, t - 1),
                 action_conf=np.ones(t - 1, np.float32), reward=reward)
    return root / "store", labels
