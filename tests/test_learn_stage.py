"""The learner stage over a real frame store and label files (vlv.data formats), for every learner."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from tests.conftest import compose_cfg
from vlv.data.datasets import QuadrupleDataset
from vlv.labels.rewards import mc_returns
from vlv.learn import load_value_function
from vlv.learn.bc import load_bc_policy
from vlv.learn.datamodule import with_returns
from vlv.learn.learner_stage import train_value_learner
from vlv.schema import plain


def _model(name: str) -> dict:
    """conf/model/<name>.yaml as the learner stage gets it (every key; sizes changed by each test)."""
    return plain(compose_cfg([f"model={name}", "scale=tiny"]), "model")


def test_mc_returns_follow_the_store_videos(store_and_labels):
    store, labels = store_and_labels
    ds = with_returns(QuadrupleDataset(store, labels), 0.5)
    g = mc_returns(ds.base.reward[0], 0.5)
    assert torch.allclose(ds[4]["return"], torch.from_numpy(g[4]))       # video 0, t = 4
    assert float(ds[4]["return"][1]) == 0.5     # transition 4 -> 5, reward at frame 6: gamma^1
    assert float(ds[5]["return"][1]) == 1.0     # transition 5 -> 6 enters it


@pytest.mark.parametrize("name,views", [("dqn", 1), ("mc", 1), ("strong", 1), ("strong_vlv", 4), ("bc", 1)])
def test_stage_trains_each_learner(store_and_labels, tmp_path, name, views):
    store, labels = store_and_labels
    model = {**_model(name), "arch": "small", "width": 4,
             "views": views, "lr": 1e-3, "batch_size": 4, "steps": 3, "num_workers": 0, "ckpt_every": 2}
    model.update({"bc_horizon": 4, "hidden": 16} if name == "bc" else {"gamma": 0.9, "target_sync": 2})
    cfg = OmegaConf.create({
        "seed": 0, "scale": {"image_size": 16}, "model": model,
        "trainer": {"accelerator": "cpu", "enable_progress_bar": False, "log_every_n_steps": 1},
    })
    ckpt = train_value_learner(cfg, store, labels if name != "strong" else None, tmp_path)
    assert ckpt.is_file() and (tmp_path / "checkpoints" / "last.ckpt").is_file()
    if name == "bc":
        policy = load_bc_policy(ckpt)
        policy.reset()
        assert policy.act({"rgb": np.zeros((16, 16, 3), np.uint8), "goal": 1}) in (0, 1, 2, 3)
    else:
        vf = load_value_function(tmp_path)
        assert vf.views == views and vf.image_size == 16
        assert vf.all_values(torch.zeros(2, 3 * views, 16, 16, dtype=torch.uint8)).shape == (2, 5)


@pytest.mark.parametrize("options", [{"return_bound": True}, {"n_step": 3},
                                     {"n_step": 3, "return_bound": True}])
@pytest.mark.parametrize("name", ["dqn", "strong_vlv"])
def test_stage_gives_dqn_returns_and_nstep_targets(store_and_labels, tmp_path, options, name):
    """The stage hands the bound its Monte Carlo returns and n-step targets their frames and parts
    (the learner raises when a batch lacks them), for Double DQN alone and for its stream in
    Strong Supervision + VLV."""
    store, labels = store_and_labels
    model = {**_model(name), "width": 4, "gamma": 0.9, "batch_size": 4, "steps": 2, "target_sync": 2,
             "num_workers": 0, **options}
    cfg = OmegaConf.create({
        "seed": 0, "scale": {"image_size": 16}, "model": model,
        "trainer": {"accelerator": "cpu", "enable_progress_bar": False, "log_every_n_steps": 1},
    })
    ckpt = train_value_learner(cfg, store, labels, tmp_path)
    hp = torch.load(ckpt, weights_only=True)["hyper_parameters"]
    assert hp["return_bound"] is options.get("return_bound", False)
    assert hp["n_step"] == options.get("n_step", 1)


def test_stage_needs_labels_for_q_learning(store_and_labels, tmp_path):
    store, _ = store_and_labels
    cfg = OmegaConf.create({"seed": 0, "model": {**_model("dqn"), "width": 4, "steps": 1, "batch_size": 2}})
    with pytest.raises(ValueError, match="pseudo-labels"):
        train_value_learner(cfg, store, None, tmp_path)


def test_ctrl_c_is_deferred_to_the_training_loop() -> None:
    """The first SIGINT only sets a flag (raised at the next batch end); a second one interrupts at once."""
    import os
    import signal

    from vlv.learn.fit import InterruptAtBatchEnd

    before = signal.getsignal(signal.SIGINT)
    stopper = InterruptAtBatchEnd()
    stopper.install()
    try:
        os.kill(os.getpid(), signal.SIGINT)
        assert stopper.requested
        with pytest.raises(KeyboardInterrupt):
            stopper.on_train_batch_end(None)
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    finally:
        stopper.restore()
    assert signal.getsignal(signal.SIGINT) is before
