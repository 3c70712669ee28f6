"""Trunk pretraining (`pretrain=seg`): the trunk it saves is the one the learner starts from."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from vlv.labels.pretrain import TRUNK_NAME, pretrain_trunk, trunk_width
from vlv.labels.segnet import NUM_SEG_CLASSES, build_segnet
from vlv.labels.trunk import load_trunk_weights
from vlv.learn.nets import QNet
from vlv.pipeline.stages import Pipeline


def test_trunk_segnet_has_the_qnet_trunk_and_full_size_logits():
    net = build_segnet("trunk", width=8, depth=3)
    out = net(torch.zeros(2, 3, 32, 32))
    assert out.shape == (2, NUM_SEG_CLASSES, 32, 32)
    q = QNet("small", width=8, image_size=32)
    assert net.trunk.state_dict().keys() == q.trunk.state_dict().keys()


def test_trunk_width_follows_the_model():
    assert trunk_width({"arch": "small", "width": 24}) == 24
    assert trunk_width({"arch": "paper", "width": 16}) == 64


@pytest.mark.slow
def test_pretrained_trunk_loads_into_a_qnet(tmp_path: Path):
    cfg = {"images": 12, "steps": 3, "batch": 4, "eval_images": 0, "lr": 2e-3, "seed": 0,
           "class_weight_power": 0.5, "class_weight_cap": 5.0, "split": "external", "look_at_prob": 0.7,
           "renderer": "tiny", "room_types": False}
    path = pretrain_trunk(0, 1, 32, 8, cfg, tmp_path, {"enable_progress_bar": False})
    assert path == tmp_path / TRUNK_NAME and path.is_file()
    assert not list(tmp_path.glob("*.ckpt"))  # only the trunk is kept
    info = json.loads((tmp_path / "pretrain.json").read_text())
    assert info["width"] == 8 and info["images"] == 12 and info["layers"] == 3
    saved = torch.load(path, weights_only=True)
    fresh = QNet("small", width=8, image_size=32)
    before = fresh.trunk.conv1.weight.detach().clone()
    trained = QNet("small", width=8, image_size=32, pretrained_path=path)
    assert torch.equal(trained.trunk.conv1.weight, saved["conv1.weight"])
    assert not torch.equal(before, saved["conv1.weight"])
    with pytest.raises(ValueError, match="width"):  # a trunk of another width names the mismatch
        load_trunk_weights(QNet("small", width=16, image_size=32).trunk, path)


def _pipeline(tiny_cfg, tmp_path: Path, *overrides: str) -> Pipeline:
    cfg = tiny_cfg("+experiment=vlv_syn_ablation", *overrides)
    OmegaConf.resolve(cfg)
    return Pipeline(cfg, tmp_path / "run")


def test_pretrain_none_leaves_the_learner_config_alone(tiny_cfg, tmp_path: Path):
    p = _pipeline(tiny_cfg, tmp_path, "pretrain=none")
    assert not p.trunk_pretrained() and p.pretrained_cfg() is p.cfg
    assert "pretrain" not in p.stage("learner").deps(p)
    with pytest.raises(ValueError, match="needs pretrain=seg"):
        p.get("pretrain")


@pytest.mark.slow
def test_pretrain_seg_points_the_learner_at_the_stage_trunk(tiny_cfg, tmp_path: Path):
    p = _pipeline(tiny_cfg, tmp_path, "pretrain=seg", "scale.pretrain.images=8", "scale.pretrain.steps=2",
                  "scale.pretrain.eval_images=0", "trainer.enable_progress_bar=false")
    cfg = p.pretrained_cfg()
    assert p.stage("learner").deps(p)["pretrain"] == p.key("pretrain")
    assert Path(cfg.model.pretrained_path) == p.get("pretrain") / TRUNK_NAME
    assert p.cfg.model.pretrained_path is None  # the run's own config is not changed
    # a different pretraining recipe is a different stage, so a different learner key
    q = _pipeline(tiny_cfg, tmp_path, "pretrain=seg", "scale.pretrain.images=8", "scale.pretrain.steps=3",
                  "scale.pretrain.eval_images=0", "trainer.enable_progress_bar=false")
    assert q.key("pretrain") != p.key("pretrain") and q.key("learner") != p.key("learner")


def test_pretrain_and_a_weights_file_are_refused_and_rl_takes_it_with_a_resnet(tiny_cfg, tmp_path: Path):
    """A weights file and the pretrain stage cannot both start a trunk. The RL rows' RGB ResNet starts from
    a trunk pretrained at its own depth (all 4 stages); a depth-only row has no trunk to start."""
    p = _pipeline(tiny_cfg, tmp_path, "pretrain=seg", "model.pretrained_path=/x/resnet18.pth")
    with pytest.raises(ValueError, match="both set"):
        p.key("learner")
    depth = tiny_cfg("+experiment=rl_depth_3cnn_dense", "pretrain=seg")
    OmegaConf.resolve(depth)
    q = Pipeline(depth, tmp_path / "rl")
    assert q.pretrained_cfg() is q.cfg and "pretrain" not in q.stage("learner").deps(q)
    rgb = tiny_cfg("+experiment=rl_rgb_resnet_dense", "pretrain=seg", "scale.pretrain.images=8",
                   "scale.pretrain.steps=2", "scale.pretrain.eval_images=0",
                   "trainer.enable_progress_bar=false")
    OmegaConf.resolve(rgb)
    r = Pipeline(rgb, tmp_path / "rl2")
    cfg = r.pretrained_cfg()
    assert r.stage("learner").deps(r)["pretrain"] == r.key("pretrain")
    state = torch.load(cfg.model.pretrained_path, map_location="cpu", weights_only=True)
    assert any(k.startswith("layer4.") for k in state)   # rgb_layers: 4, the whole conv part
