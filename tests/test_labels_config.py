"""The labels config groups compose with the project config at every scale, and the bench runs."""

from __future__ import annotations

import json

import pytest
from omegaconf import OmegaConf

from tests.conftest import compose_cfg
from vlv.bench.labels import main as bench_main
from vlv.labels.inverse import build_inverse
from vlv.labels.rewards import reward_settings


@pytest.mark.parametrize(("scale", "reward"), [("tiny", "detector"), ("small", "true_detections"),
                                             ("paper", "true_rewards")])
def test_groups_compose_and_build(scale: str, reward: str) -> None:
    cfg = compose_cfg([f"scale={scale}", f"reward={reward}", "paths.output_dir=/tmp/x"])
    inv = OmegaConf.to_container(cfg.inverse, resolve=True)
    det = OmegaConf.to_container(cfg.detector, resolve=True)
    assert inv["steps"] == cfg.scale.inverse.steps and inv["batch"] == cfg.scale.inverse.batch
    assert det["name"] == "ours" and det["images"] == cfg.scale.detector.images
    assert reward_settings(OmegaConf.to_container(cfg.reward, resolve=True))["source"] == reward
    model = build_inverse(inv)
    assert model.trunk.layers == inv["trunk_layers"] and model.trunk.width == inv["width"]


def test_coco_detector_group_composes() -> None:
    cfg = compose_cfg(["detector=coco_maskrcnn", "scale=tiny", "paths.output_dir=/tmp/x"])
    det = OmegaConf.to_container(cfg.detector, resolve=True)
    assert det["name"] == "coco_maskrcnn" and "weights_path" in det


def test_bench_prints_json_last(capsys) -> None:
    out = bench_main(["--scale", "tiny", "--seconds", "0.05", "--threads", "1"])
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert json.loads(last) == out
    for key in ("inverse_train_samples_per_s", "pseudo_label_pairs_per_s", "detector_train_images_per_s",
                "detector_detect_images_per_s"):
        assert out[key] > 0


def test_all_detections_rewards_every_frame_the_detector_fires_on() -> None:
    """`reward=all_detections` is the paper's rule with quantile 1 (the same config, so the same cache keys as
    `reward.quantile=1.0`), and it rewards exactly the frames scoring >= fires_at."""
    import numpy as np

    from vlv.labels.rewards import detector_rewards

    cfg = compose_cfg(["+experiment=vlv_yt", "reward=all_detections", "paths.output_dir=/tmp/x"])
    same = compose_cfg(["+experiment=vlv_yt", "reward.quantile=1.0", "paths.output_dir=/tmp/x"])
    assert OmegaConf.to_container(cfg.reward) == OmegaConf.to_container(same.reward)
    settings = reward_settings(OmegaConf.to_container(cfg.reward, resolve=True))
    assert settings["rule"] == "top_detections" and settings["quantile"] == 1.0
    scores = {"v": np.array([[0.2, 0.6, 0.5, 0.0, 0.99], [0.7, 0.49, 0.1, 0.0, 0.51]], np.float32)}
    r = detector_rewards(scores, settings)["v"]
    np.testing.assert_array_equal(r, [[0, 1, 1, 0, 1], [1, 0, 0, 0, 1]])
