"""Pseudo-labelling: psi's actions agree with the true ones on a V_syn-like store, files match what
QuadrupleDataset reads, and data without ground truth gets clear errors where truth is needed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.test_labels_helpers import (  # noqa: F401 (fixture)
    interaction_store,
    trained_detector,
    trained_inverse,
    yt_like_store,
)
from vlv.data.datasets import QuadrupleDataset
from vlv.labels.detector import load_detector
from vlv.labels.pseudo import pseudo_label
from vlv.sim.classes import NUM_CLASSES


def _syn():
    return interaction_store("syn", n_frames=120, seed=7)  # other episodes than psi was trained on


def test_pseudo_labels_agree_with_true_actions(tmp_path) -> None:
    st = _syn()
    det = load_detector(trained_detector())
    out = pseudo_label(st, trained_inverse(), "true_detections", det, tmp_path, progress=False)
    summary = json.loads((out / "summary.json").read_text())
    correct = total = 0
    for v in st.videos:
        with np.load(out / f"{v.name}.npz") as z:
            a, c, r, s = z["action"], z["action_conf"], z["reward"], z["det_score"]
        assert a.dtype == np.int64 and a.shape == (v.length - 1,) and c.dtype == np.float32
        assert r.shape == s.shape == (v.length, NUM_CLASSES) and r.dtype == s.dtype == np.float32
        np.testing.assert_array_equal(r, st.meta(v.name)["visible"].astype(np.float32))
        np.testing.assert_allclose(s, det.scores(np.asarray(st.frames(v.name))[:, 0]), rtol=1e-5)
        truth = st.meta(v.name)["action"]
        correct += int((a == truth).sum())
        total += len(a)
    assert summary["action_source"] == "psi" and summary["pairs"] == total
    assert summary["psi_accuracy"] == pytest.approx(correct / total)
    assert summary["psi_accuracy"] > 0.6  # chance is 1/3
    assert np.array(summary["psi_confusion"]).sum() == total
    quality = summary["reward_quality"]  # every detector rule against the true visibility
    assert set(quality) == {"top_detections", "fixed", "top_frames"}
    for agree in quality.values():
        assert set(agree) == {"bed", "chair", "couch", "dining_table", "toilet"}
        assert all(0.0 <= v[k] <= 1.0 for v in agree.values() for k in ("agreement", "precision", "recall"))
    # top_frames rewards a fixed 10% of the frames for every class
    assert all(v["rate"] == pytest.approx(0.1, abs=0.02) for v in quality["top_frames"].values())
    ds = QuadrupleDataset(st, out)  # the learners' reader accepts the files
    assert len(ds) == total and ds[0]["reward"].shape == (NUM_CLASSES,)


def test_true_actions_and_true_rewards(tmp_path) -> None:
    st = _syn()
    out = pseudo_label(st, None, {"source": "true_rewards"}, None, tmp_path, true_actions=True,
                       progress=False)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["action_source"] == "true" and "psi_accuracy" not in summary
    for v in st.videos:
        with np.load(out / f"{v.name}.npz") as z:
            np.testing.assert_array_equal(z["action"], st.meta(v.name)["action"])
            assert (z["action_conf"] == 1).all() and (z["det_score"] == 0).all()
            np.testing.assert_array_equal(z["reward"], (st.meta(v.name)["dist"] <= 1.0).astype(np.float32))


def test_video_data_gets_action_distribution_and_detector_rewards(tmp_path) -> None:
    st = yt_like_store()
    det = load_detector(trained_detector())
    out = pseudo_label(st, trained_inverse(), {"source": "detector", "rule": "top_frames", "quantile": 0.2},
                       det, tmp_path, progress=False)
    summary = json.loads((out / "summary.json").read_text())
    dist = summary["action_distribution"]
    assert set(dist) == {"forward", "left", "right"} and sum(dist.values()) == pytest.approx(1.0)
    assert "psi_accuracy" not in summary and "reward_quality" not in summary
    frames = sum(v.length for v in st.videos)
    assert sum(summary["reward_rate"].values()) == pytest.approx(NUM_CLASSES * round(0.2 * frames) / frames)


def test_errors_on_data_without_ground_truth(tmp_path) -> None:
    st = yt_like_store()
    det = load_detector(trained_detector())
    with pytest.raises(ValueError, match="no \\(or unknown\\) true actions"):
        pseudo_label(st, None, "detector", det, tmp_path, true_actions=True, progress=False)
    with pytest.raises(ValueError, match="ground truth"):
        pseudo_label(st, trained_inverse(), "true_rewards", None, tmp_path, progress=False)
    with pytest.raises(ValueError, match="needs inverse_ckpt"):
        pseudo_label(st, None, "detector", det, tmp_path, progress=False)
    with pytest.raises(FileNotFoundError, match="inverse model checkpoint not found"):
        pseudo_label(st, tmp_path / "none.ckpt", "detector", det, tmp_path, progress=False)
