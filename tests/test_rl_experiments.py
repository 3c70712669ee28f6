"""Every RL row of Table 1 composes with the paper's budgets and trains at scale=tiny via train_ppo_stage."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from tests.conftest import CONF_DIR, compose_cfg
from vlv.config import validate
from vlv.rl.ppo import stage_env_kwargs, stage_house_seeds, train_ppo_stage

RL = sorted(
    p.stem for p in (Path(CONF_DIR) / "experiment").glob("*.yaml") if p.stem.startswith(("rl_", "bc_rl_"))
)
# Table 1: (frames at scale=paper, houses, reward, inputs)
PAPER = {
    "rl_rgbd_resnet_sparse_100k": (100_000, ["train"], "sparse", ("rgbd", "resnet")),
    "rl_rgbd_resnet_dense": (10_000_000, ["train", "video"], "dense", ("rgbd", "resnet")),
    "rl_rgbd_3cnn_dense": (38_000_000, ["train", "video"], "dense", ("rgbd", "3cnn")),
    "rl_rgb_resnet_dense": (20_000_000, ["train"], "dense", ("rgb", "resnet")),
    "rl_depth_3cnn_dense": (38_000_000, ["train"], "dense", ("depth", "3cnn")),
    "bc_rl_yt": (12_000_000, ["train"], "dense", ("rgb", "resnet")),
    "bc_rl_syn": (12_000_000, ["train"], "dense", ("rgb", "resnet")),
}




def test_every_rl_row_of_table_1_exists():
    assert sorted(PAPER) == RL


@pytest.mark.parametrize("name", RL)
def test_rl_rows_have_the_papers_budgets_and_houses(name):
    frames, splits, reward, (sensors, rgb) = PAPER[name]
    cfg = compose_cfg([f"+experiment={name}", "scale=paper", "paths.output_dir=/tmp/x"])
    OmegaConf.resolve(cfg)
    validate(cfg)
    m = cfg.model
    assert (m.name, m.frames, list(m.env_splits), m.reward, m.sensors, m.rgb_encoder) == (
        "ppo",
        frames,
        splits,
        reward,
        sensors,
        rgb,
    )
    assert m.allow_stop is False and cfg.table.paper_frames.startswith(f"{frames // 10**6 or 100}")
    assert len(stage_house_seeds(cfg)) == sum({"train": 15, "video": 85}[s] for s in splits)
    small = compose_cfg([f"+experiment={name}", "scale=small", "paths.output_dir=/tmp/x"])
    if name == "rl_rgbd_resnet_sparse_100k":
        assert small.model.frames == 100_000  # the 100K row at its real budget
    if name.startswith("bc_rl"):
        assert m.init == "bc" and (m.rgb_arch, m.rgb_width, m.features_dim) == (
            m.bc.arch,
            m.bc.width,
            m.bc.hidden,
        )


def _bc_checkpoint(cfg, path: Path) -> Path:
    """A BCLearner of the experiment's model.bc sizes, in the checkpoint layout fit_learner writes."""
    from vlv.learn.bc import BCLearner

    b = cfg.model.bc
    learner = BCLearner(
        b.arch, int(b.width), int(b.hidden), bool(b.with_stop), image_size=int(cfg.scale.image_size)
    )
    torch.save(
        {"state_dict": learner.state_dict(), "hyper_parameters": dict(learner.hparams), "vlv_learner": "bc"},
        path,
    )
    return path


@pytest.mark.parametrize("name", RL)
def test_rl_rows_train_at_scale_tiny(name, tiny_cfg, tmp_path):
    from lightning.pytorch.loggers import CSVLogger

    cfg = tiny_cfg(f"+experiment={name}")
    OmegaConf.resolve(cfg)
    kws = stage_env_kwargs(cfg)
    assert len(kws) == cfg.model.n_envs and kws[0]["img_size"] == cfg.scale.image_size
    assert kws[0]["reward"] == cfg.model.reward
    bc = _bc_checkpoint(cfg, tmp_path / "bc.ckpt") if cfg.model.init == "bc" else None
    logger = CSVLogger(str(tmp_path / "logs"), name="learner", version="")
    path = train_ppo_stage(cfg, tmp_path / "learner", [logger], bc)
    meta = json.loads((path.parent / "ppo.json").read_text())
    assert path.name == "ppo.zip" and meta["frames"] == cfg.model.frames == 64
    assert (meta["bc_init"] is not None) == (cfg.model.init == "bc")
    assert (tmp_path / "logs" / "learner" / "metrics.csv").is_file()
    if name.startswith("bc_rl"):
        with pytest.raises(ValueError, match="needs the BC checkpoint"):
            train_ppo_stage(cfg, tmp_path / "again", [], None)
    if name == "rl_depth_3cnn_dense":
        _evaluate_in_both_stop_modes(cfg, path, tmp_path)


def _evaluate_in_both_stop_modes(cfg, path: Path, tmp_path: Path) -> None:
    """The same evaluation loop as every method: the stop criterion (true detections here) at every step."""
    from vlv.evaluate.eval_stages import split_episodes
    from vlv.evaluate.runner import evaluate
    from vlv.rl.agent import PPOAgentFactory

    episodes, worlds = split_episodes(cfg, "test", 2, 0)
    factory = PPOAgentFactory(str(path), detector="true", thresholds=1.0)
    metrics = evaluate(
        factory, episodes, worlds, 1, tmp_path / "run", stop="both", max_steps=15, bootstrap=50
    )
    assert (tmp_path / "run" / "metrics.json").is_file()
    for mode in ("oracle_stop", "policy_stop"):
        assert 0.0 <= metrics["summary"][mode]["success"] <= 1.0
    assert all(ep["steps"] <= 15 for ep in metrics["per_episode"])
