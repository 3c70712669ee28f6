"""The learner configs compose, build the learners they name, and the branching sweep is well formed."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from vlv.learn.fit import build_learner

CONF = str(Path(__file__).resolve().parents[1] / "conf")
MODELS = ("dqn", "td0", "mc", "strong", "strong_vlv", "bc")


@pytest.mark.parametrize("name", MODELS)
def test_model_config_builds_its_learner(name):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("train", overrides=[f"model={name}", "scale=tiny"])
    m = cfg.model
    budget = cfg.scale.bc if name == "bc" else cfg.scale.learner  # BC batches are whole sequences
    assert m.name == name and m.batch_size == budget.batch and m.steps == budget.steps
    for key in ("arch", "lr", "views"):
        assert key in m
    learner = build_learner(OmegaConf.to_container(m, resolve=True), image_size=16)
    assert learner.learner_name == name


def test_branching_experiment_sets_sizes_for_every_learner():
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        for name in ("dqn", "td0", "mc"):
            cfg = compose("train", overrides=["+experiment=branching", f"model={name}"])
            assert cfg.model.name == name and cfg.model.width == 4 and cfg.stages == ["branching"]
            assert list(cfg.branching.mix) == [0.5, 0.495, 0.005]
        sweep = compose("train", overrides=["+sweep=branching"], return_hydra_config=True)
    assert str(sweep.hydra.mode).endswith("MULTIRUN")
    assert sweep.hydra.sweeper.params["model"] == "dqn,td0,mc"
    assert sweep.hydra.sweeper.params["+experiment"] == "branching"


def test_bad_model_values_are_rejected_by_name():
    dqn, td0 = "vlv.learn.dqn.DQNLearner", "vlv.learn.policy_eval.TD0Learner"
    with pytest.raises(ValueError, match="model.loss"):
        build_learner({"_target_": dqn, "name": "dqn", "loss": "l1"}, image_size=16)
    with pytest.raises(ValueError, match="non-class"):  # PPO is built by a function, not a learner class
        build_learner({"_target_": "vlv.rl.ppo.build_model", "name": "ppo"}, image_size=16)
    with pytest.raises(ValueError, match="unknown arch"):
        build_learner({"_target_": td0, "name": "td0", "arch": "huge"}, image_size=16)
    with pytest.raises(FileNotFoundError, match="weights not found"):
        build_learner({"_target_": dqn, "name": "dqn", "arch": "paper", "pretrained_path": "/no/r18.pt"},
                      image_size=32)
