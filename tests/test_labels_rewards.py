"""Reward sources: the top-quantile rule, the ground-truth sources, and their errors on real-video data."""

from __future__ import annotations

import numpy as np
import pytest

from tests.test_labels_helpers import interaction_store, trained_detector, yt_like_store  # noqa: F401 (fixture)
from vlv.labels.detector import load_detector
from vlv.labels.rewards import (
    OFFICIAL_THRESHOLDS,
    compute_rewards,
    detection_thresholds,
    detector_rewards,
    reward_settings,
    top_fraction,
)
from vlv.sim.classes import NUM_CLASSES, SUCCESS_DISTANCE


@pytest.mark.parametrize("quantile", [0.1, 0.25, 0.0, 1.0])
def test_top_quantile_rule_gives_the_stated_fraction(quantile: float) -> None:
    rng = np.random.default_rng(3)
    scores = {f"v{i}": rng.random((n, NUM_CLASSES)).astype(np.float32) for i, n in enumerate((40, 61, 36))}
    rewards = top_fraction(scores, quantile)
    flat_s = np.concatenate(list(scores.values()))
    flat_r = np.concatenate([rewards[k] for k in scores])
    assert flat_r.shape == flat_s.shape and flat_r.dtype == np.float32
    k = round(quantile * len(flat_s))
    np.testing.assert_array_equal(flat_r.sum(0), np.full(NUM_CLASSES, k))
    for c in range(NUM_CLASSES):  # the rewarded frames are exactly the k highest scores of class c
        if 0 < k < len(flat_s):
            assert flat_s[flat_r[:, c] == 1, c].min() > flat_s[flat_r[:, c] == 0, c].max()


def test_top_quantile_is_over_the_whole_dataset_not_per_video() -> None:
    zeros = np.zeros((10, NUM_CLASSES), np.float32)
    scores = {"dark": zeros, "bright": zeros + 1}
    r = top_fraction(scores, 0.5)
    assert r["dark"].sum() == 0 and r["bright"].sum() == 10 * NUM_CLASSES
    with pytest.raises(ValueError, match="quantile"):
        top_fraction(scores, 1.5)


def test_detector_source_scores_every_frame_of_the_store() -> None:
    st = interaction_store()
    det = load_detector(trained_detector())
    r = compute_rewards({"source": "detector", "rule": "top_frames", "quantile": 0.1}, st, det,
                        progress=False)
    assert set(r) == {v.name for v in st.videos}
    total = sum(v.length for v in st.videos)
    np.testing.assert_array_equal(sum(x.sum(0) for x in r.values()), np.full(NUM_CLASSES, round(0.1 * total)))
    with pytest.raises(ValueError, match="needs a detector"):
        compute_rewards("detector", st, None)


def test_true_sources_follow_the_ground_truth() -> None:
    st = interaction_store()
    vis = compute_rewards("true_detections", st)
    near = compute_rewards({"source": "true_rewards"}, st)
    for v in st.videos:
        meta = st.meta(v.name)
        np.testing.assert_array_equal(vis[v.name], meta["visible"].astype(np.float32))
        np.testing.assert_array_equal(near[v.name], (meta["dist"] <= SUCCESS_DISTANCE).astype(np.float32))
        assert vis[v.name].shape == (v.length, NUM_CLASSES)
    # a larger success distance can only add reward frames
    far = compute_rewards({"source": "true_rewards", "success_distance": 3.0}, st)
    assert sum(x.sum() for x in far.values()) >= sum(x.sum() for x in near.values())
    assert any(x.sum() > 0 for x in vis.values())  # the fixture house's objects are seen


def test_true_sources_on_video_data_without_ground_truth_raise() -> None:
    st = yt_like_store()
    for source in ("true_detections", "true_rewards"):
        with pytest.raises(ValueError, match="ground truth"):
            compute_rewards(source, st)


def test_unknown_source_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown reward source 'oracle'"):
        reward_settings("oracle")
    assert reward_settings("detector")["quantile"] == pytest.approx(0.10)


def test_top_detections_rewards_the_top_of_each_class_s_detections() -> None:
    """The paper's rule, worked by hand. Class 0 (bed) fires (score >= 0.5) on 20 of 100 frames with scores
    0.51..0.70: its top 10% are the two highest, 0.69 and 0.70. Class 1 fires on 60 frames: its top 10%
    are six frames. Class 2 never fires: no reward at all, where the top-frames rule would reward 10 frames
    that do not show it."""
    s = np.zeros((100, NUM_CLASSES))
    s[:20, 0] = 0.51 + 0.01 * np.arange(20)          # 0.51 .. 0.70
    s[20:, 0] = 0.3                                  # never a detection
    s[:60, 1] = 0.5 + 0.005 * np.arange(60)
    s[:, 2] = np.linspace(0.0, 0.4, 100)             # below fires_at everywhere
    scores = {"a": s[:50].astype(np.float32), "b": s[50:].astype(np.float32)}
    cfg = {**reward_settings("detector"), "quantile": 0.1, "fires_at": 0.5}
    t = detection_thresholds(scores, 0.1, 0.5)
    assert t[0] == pytest.approx(0.69, abs=1e-6) and t[2] == float("inf")
    r = detector_rewards(scores, cfg)
    flat = np.concatenate([r["a"], r["b"]])
    assert flat.dtype == np.float32 and flat.shape == (100, NUM_CLASSES)
    np.testing.assert_array_equal(np.flatnonzero(flat[:, 0]), [18, 19])
    np.testing.assert_array_equal(np.flatnonzero(flat[:, 1]), np.arange(54, 60))
    assert flat[:, 2].sum() == 0
    assert detector_rewards(scores, {**cfg, "rule": "top_frames"})["a"][:, 2].sum() + \
        detector_rewards(scores, {**cfg, "rule": "top_frames"})["b"][:, 2].sum() == 10
    # fixed thresholds: strictly above each class's value
    fixed = detector_rewards(scores, {**cfg, "rule": "fixed", "thresholds": [0.605, 0.7025, 0.9, 0.9, 0.9]})
    flat = np.concatenate([fixed["a"], fixed["b"]])
    assert flat[:, 0].sum() == 10 and flat[:, 1].sum() == 19 and flat[:, 2].sum() == 0
    assert reward_settings("detector")["rule"] == "top_detections"
    assert reward_settings("detector")["thresholds"] == list(OFFICIAL_THRESHOLDS)
    with pytest.raises(ValueError, match="reward.rule"):
        reward_settings({"source": "detector", "rule": "median"})
    with pytest.raises(ValueError, match="one value per class"):
        detector_rewards(scores, {**cfg, "rule": "fixed", "thresholds": [0.5]})
