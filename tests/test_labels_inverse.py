"""The inverse model psi: it learns rendered interaction data, round-trips through a checkpoint, and
fails clearly on bad checkpoints and bad pretrained weights."""

from __future__ import annotations

import json

import lightning.pytorch as pl
import numpy as np
import pytest
import torch
import torchvision
from torch.utils.data import DataLoader

from tests.test_labels_helpers import INVERSE_CFG, interaction_store, trained_inverse  # noqa: F401 (fixture)
from vlv.data.datasets import PairDataset
from vlv.labels.inverse import build_inverse, load_inverse, predict_actions, split_videos
from vlv.labels.trunk import ResNetTrunk, load_trunk_weights


def _held_out_pairs():
    st = interaction_store()
    val = json.loads((trained_inverse().parent / "inverse_metrics.json").read_text())["val_videos"]
    obs, nxt, act = [], [], []
    for name in val:
        f = np.asarray(st.frames(name))[:, 0]
        obs.append(f[:-1])
        nxt.append(f[1:])
        act.append(st.meta(name)["action"].astype(np.int64))
    return np.concatenate(obs), np.concatenate(nxt), np.concatenate(act), val


def test_psi_learns_interaction_data_well_above_chance() -> None:
    metrics = json.loads((trained_inverse().parent / "inverse_metrics.json").read_text())
    assert metrics["steps"] == INVERSE_CFG["steps"]
    assert metrics["val_acc"] > 0.65, metrics  # chance is 1/3 (actions drawn uniformly)
    cm = np.array(metrics["confusion"])
    assert cm.shape == (3, 3) and cm.sum() == metrics["val_pairs"]
    obs, nxt, act, _ = _held_out_pairs()
    pred, conf = predict_actions(load_inverse(trained_inverse()), obs, nxt, batch_size=25)
    assert pred.dtype == np.int64 and conf.dtype == np.float32 and pred.shape == conf.shape == act.shape
    assert ((conf >= 1 / 3 - 1e-6) & (conf <= 1 + 1e-6)).all()
    assert (pred == act).mean() == pytest.approx(metrics["val_acc"], abs=1e-6)  # same numbers, two routes


def test_validation_holds_out_whole_videos() -> None:
    st = interaction_store()
    names = [v.name for v in st.videos]
    train, val = split_videos(names, 0.25, seed=0)
    assert set(train).isdisjoint(val) and sorted(train + val) == sorted(names) and val
    assert json.loads((trained_inverse().parent / "inverse_metrics.json").read_text())["val_videos"] == val
    with pytest.raises(ValueError, match="at least 2 videos"):
        split_videos(names[:1], 0.25, 0)


def test_predict_accepts_channel_last_and_first() -> None:
    obs, nxt, _, _ = _held_out_pairs()
    model = load_inverse(trained_inverse())
    a1, c1 = predict_actions(model, obs[:8], nxt[:8])
    chw = obs[:8].transpose(0, 3, 1, 2)
    a2, c2 = predict_actions(model, chw, torch.from_numpy(nxt[:8]).permute(0, 3, 1, 2))
    np.testing.assert_array_equal(a1, a2)
    np.testing.assert_allclose(c1, c2, rtol=1e-5)
    with pytest.raises(ValueError, match="differ in length"):
        predict_actions(model, obs[:3], nxt[:2])


def test_checkpoint_round_trip_gives_identical_predictions(tmp_path) -> None:
    st = interaction_store()
    model = build_inverse(INVERSE_CFG)
    pairs = torch.utils.data.Subset(PairDataset(st), range(64))
    trainer = pl.Trainer(max_steps=3, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                         enable_model_summary=False, accelerator="cpu")
    trainer.fit(model, DataLoader(pairs, batch_size=16))
    f = np.asarray(st.frames(st.videos[0].name))[:, 0]
    before = predict_actions(model, f[:-1], f[1:])
    path = tmp_path / "psi.ckpt"
    trainer.save_checkpoint(str(path))
    after = predict_actions(load_inverse(path), f[:-1], f[1:])
    np.testing.assert_array_equal(before[0], after[0])
    np.testing.assert_allclose(before[1], after[1], rtol=1e-5, atol=1e-6)


def test_bad_checkpoints_give_clear_errors(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="not found"):
        load_inverse(tmp_path / "nope.ckpt")
    junk = tmp_path / "junk.ckpt"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a compatible inverse model"):
        load_inverse(junk)
    other = tmp_path / "other.ckpt"  # a checkpoint of a different net: keys do not fit
    torch.save({"state_dict": {"x.weight": torch.zeros(2)}, "hyper_parameters": {"trunk_layers": 1},
                "pytorch-lightning_version": pl.__version__}, other)
    with pytest.raises(ValueError, match="not a compatible inverse model"):
        load_inverse(other)


def test_pretrained_trunk_weights_load_from_a_local_file(tmp_path) -> None:
    ref = torchvision.models.resnet18(weights=None)
    path = tmp_path / "resnet18.pt"
    torch.save(ref.state_dict(), path)
    trunk = ResNetTrunk(layers=4, width=64)
    load_trunk_weights(trunk, path)
    for k, v in trunk.state_dict().items():
        torch.testing.assert_close(v, ref.state_dict()[k])
    x = torch.randn(1, 3, 64, 64)
    ref.eval()
    trunk.eval()
    body = torch.nn.Sequential(*list(ref.children())[:-2])  # torchvision's net up to layer4
    torch.testing.assert_close(trunk(x), body(x))
    with pytest.raises(FileNotFoundError, match="pretrained trunk weights not found"):
        build_inverse({**INVERSE_CFG, "pretrained_path": str(tmp_path / "missing.pt")})
    with pytest.raises(ValueError, match="needs"):  # width 8 cannot take ImageNet ResNet-18 shapes
        build_inverse({**INVERSE_CFG, "pretrained_path": str(path)})
    bad = tmp_path / "bad.pt"
    torch.save({"conv1.weight": torch.zeros(3)}, bad)
    with pytest.raises(ValueError, match="missing keys"):
        load_trunk_weights(ResNetTrunk(2, 64), bad)


def test_bad_trunk_settings_are_rejected() -> None:
    with pytest.raises(ValueError, match="trunk_layers"):
        ResNetTrunk(layers=5)
    with pytest.raises(ValueError, match="3 colour channels"):
        build_inverse(INVERSE_CFG)(torch.zeros(1, 5, 8, 8, dtype=torch.uint8), torch.zeros(1, 5, 8, 8,
                                                                                              dtype=torch.uint8))


def test_training_needs_true_actions(tmp_path) -> None:
    from tests.test_labels_helpers import TRAINER, yt_like_store
    from vlv.labels.inverse import train_inverse

    with pytest.raises(ValueError, match="no true actions"):
        train_inverse(yt_like_store(), INVERSE_CFG, TRAINER, tmp_path)
