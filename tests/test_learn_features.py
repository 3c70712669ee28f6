"""A frozen trunk (model.trunk=frozen): features computed once per frame give the image path's Q values,
the trunk stays what it started as, and the learner stage trains every value learner on the features."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from tests.conftest import compose_cfg
from vlv.data.datasets import QuadrupleDataset
from vlv.learn import load_value_function
from vlv.learn.features import FeatureQuadruples, store_features
from vlv.learn.learner_stage import train_value_learner
from vlv.learn.nets import QNet
from vlv.schema import plain


@pytest.mark.parametrize("views,fusion", [(1, "early"), (4, "early"), (4, "late")])
def test_features_give_the_image_paths_q_values(views: int, fusion: str):
    torch.manual_seed(0)
    net = QNet("small", width=4, image_size=16, views=views, fusion=fusion, freeze_trunk=True).eval()
    images = torch.randint(0, 256, (5, 3 * views, 16, 16), dtype=torch.uint8)
    feats = net.trunk_features(images)
    assert tuple(feats.shape[1:]) == net.feature_shape
    assert torch.allclose(net(images), net(feats), atol=1e-6)
    with pytest.raises(ValueError, match="trunk features"):
        net(feats[:, :, :2])


def test_a_frozen_trunk_does_not_learn_and_its_batchnorm_stays_put():
    torch.manual_seed(0)
    net = QNet("small", width=4, image_size=16, freeze_trunk=True).train()
    trunk0 = {k: v.clone() for k, v in net.trunk.state_dict().items()}
    head0 = {k: v.clone() for k, v in net.head.state_dict().items()}
    opt = torch.optim.SGD([p for p in net.parameters() if p.requires_grad], lr=0.1)
    for _ in range(3):
        loss = net(torch.randint(0, 256, (8, 3, 16, 16), dtype=torch.uint8)).square().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert not net.trunk.training
    assert all(torch.equal(trunk0[k], v) for k, v in net.trunk.state_dict().items())  # BN stats included
    assert any(not torch.equal(head0[k], v) for k, v in net.head.state_dict().items())
    with pytest.raises(ValueError, match="frozen trunk"):
        store_features(QNet("small", width=4, image_size=16), "/nonexistent", 1)


def test_feature_quadruples_match_the_images_items(store_and_labels):
    store, labels = store_and_labels
    torch.manual_seed(0)
    net = QNet("small", width=4, image_size=16, freeze_trunk=True).eval()
    base = QuadrupleDataset(store, labels)
    ds = FeatureQuadruples(base, store_features(net, store, 1, batch=5, progress=False))
    assert len(ds) == len(base) == 3 * 11
    for i in (0, 10, 11, 32):
        a, b = base[i], ds[i]
        for key in ("action", "action_conf", "reward", "index"):
            assert torch.equal(a[key], b[key]), key
        with torch.no_grad():
            assert torch.allclose(net(a["obs"][None]), net(b["obs"][None]), atol=1e-6)
            assert torch.allclose(net(a["next_obs"][None]), net(b["next_obs"][None]), atol=1e-6)


LEARNERS = [("dqn", 1, {}), ("dqn", 1, {"n_step": 3, "return_bound": True}), ("mc", 1, {}), ("td0", 1, {}),
            ("strong", 1, {}), ("strong_vlv", 4, {})]


@pytest.mark.parametrize("name,views,options", LEARNERS)
def test_the_stage_trains_each_value_learner_on_a_frozen_trunk(store_and_labels, tmp_path: Path, name: str,
                                                              views: int, options: dict):
    store, labels = store_and_labels
    torch.manual_seed(1)
    start = QNet("small", width=4, image_size=16).trunk.state_dict()
    weights = tmp_path / "trunk.pt"
    torch.save(start, weights)
    model = {**plain(compose_cfg([f"model={name}", "scale=tiny"]), "model"), "width": 4, "views": views,
             "batch_size": 4, "steps": 3, "num_workers": 2, "ckpt_every": 2, "trunk": "frozen",
             "pretrained_path": str(weights), **options}
    cfg = OmegaConf.create({"seed": 0, "model": model,
                            "trainer": {"accelerator": "cpu", "enable_progress_bar": False,
                                        "log_every_n_steps": 1}})
    ckpt = train_value_learner(cfg, store, labels if name != "strong" else None, tmp_path / "out")
    vf = load_value_function(ckpt)
    trunk = vf.learner.net.trunk.state_dict()
    assert all(torch.equal(trunk[k], v) for k, v in start.items())   # the trunk it started from
    assert vf.learner.hparams.trunk == "frozen"
    images = torch.randint(0, 256, (2, 3 * views, 16, 16), dtype=torch.uint8)
    assert vf.learner.all_values(images).shape == (2, 5)


def test_frozen_is_a_checked_option():
    with pytest.raises(ValueError, match="model.trunk"):
        from vlv.learn.dqn import DQNLearner

        DQNLearner(trunk="thawed", width=4, image_size=16)
    assert compose_cfg(["model=dqn", "model.trunk=frozen"]).model.trunk == "frozen"
