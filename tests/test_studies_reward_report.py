"""`vlv.studies.reward_report`: each reward rule's precision and recall, and the threshold sweep, counted
by hand."""

from __future__ import annotations

import numpy as np
import pytest

from vlv.sim.classes import NUM_CLASSES


def test_report_tables_each_rule(tmp_path) -> None:
    """`vlv.studies.reward_report` prints each rule's precision and recall per class from a labels summary,
    and a summary without ground truth is an error that says why."""
    import json

    from vlv.studies.reward_report import load_summary, main, quality_rows

    q = {c: {"precision": 0.5, "recall": 0.25, "rate": 0.1, "agreement": 0.9}
         for c in ("bed", "chair", "couch", "dining_table", "toilet")}
    summary = {"frames": 40, "reward_quality": {"top_detections": q, "top_frames": q},
               "true_visible_rate": dict.fromkeys(q, 0.2)}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    rows = quality_rows(load_summary(tmp_path))
    assert len(rows) == 10 and rows[0] == ["top_detections", "bed", "0.500", "0.250", "0.100", "0.200"]
    main([str(tmp_path), "--json", str(tmp_path / "q.json")])
    assert json.loads((tmp_path / "q.json").read_text())["frames"] == 40
    (tmp_path / "summary.json").write_text(json.dumps({"frames": 3}))
    with pytest.raises(ValueError, match="no reward_quality"):
        load_summary(tmp_path)


def test_threshold_sweep_known_counts(tmp_path) -> None:
    """The sweep's precision, recall, F1 and distances, counted by hand on 10 frames; the CLI reads them back
    from a labels directory and the frame store it labelled, and a missing labels file is an error."""
    import json

    from vlv.data.store import FrameStore
    from vlv.studies.reward_report import load_scores, main, threshold_sweep

    scores = np.zeros((10, NUM_CLASSES))
    scores[:, 0] = [0.95, 0.9, 0.8, 0.6, 0.4, 0.3, 0.2, 0.1, 0.0, 0.0]
    visible = np.zeros((10, NUM_CLASSES), bool)
    visible[[0, 2, 4, 6], 0] = True
    dist = np.tile(np.arange(10, dtype=np.float64)[:, None], (1, NUM_CLASSES))
    rows = threshold_sweep(scores, visible, dist, thresholds=(0.5, 0.85))
    bed = {r["threshold"]: r for r in rows if r["class"] == "bed"}
    # >= 0.5: frames 0-3 rewarded, 0 and 2 visible -> precision 2/4, recall 2/4; distances 0..3 -> median 1.5
    assert bed[0.5]["rate"] == pytest.approx(0.4) and bed[0.5]["precision"] == pytest.approx(0.5)
    assert bed[0.5]["recall"] == pytest.approx(0.5) and bed[0.5]["f1"] == pytest.approx(0.5)
    assert bed[0.5]["median_dist"] == pytest.approx(1.5)
    assert bed[0.5]["visible_median_dist"] == pytest.approx(3.0)
    # >= 0.85: frames 0-1, one visible -> precision 1/2, recall 1/4, F1 = 2 * 0.5 * 0.25 / 0.75 = 1/3
    assert bed[0.85]["precision"] == pytest.approx(0.5) and bed[0.85]["recall"] == pytest.approx(0.25)
    assert bed[0.85]["f1"] == pytest.approx(1 / 3)
    chair = [r for r in rows if r["class"] == "chair"]
    assert all(r["rate"] == 0 and r["f1"] == 0 and r["median_dist"] is None for r in chair)
    with pytest.raises(ValueError, match="must both be"):
        threshold_sweep(scores[:, :2], visible[:, :2])

    store = FrameStore.create(tmp_path / "store", source="syn", image_size=8, views=1)
    labels = tmp_path / "labels"
    labels.mkdir()
    for name, sl in (("a", slice(0, 6)), ("b", slice(6, 10))):
        n = sl.stop - sl.start
        store.write_video(name, np.zeros((n, 1, 8, 8, 3), np.uint8),
                          meta={"visible": visible[sl], "dist": dist[sl].astype(np.float32)})
        np.savez(labels / f"{name}.npz", det_score=scores[sl].astype(np.float32))
    s, v, d = load_scores(labels, tmp_path / "store")
    np.testing.assert_allclose(s, scores, atol=1e-6)
    np.testing.assert_array_equal(v, visible)
    q = {c: {"precision": 0.5, "recall": 0.25, "rate": 0.1, "agreement": 0.9}
         for c in ("bed", "chair", "couch", "dining_table", "toilet")}
    (labels / "summary.json").write_text(json.dumps({"frames": 10, "reward_quality": {"fixed": q}}))
    main([str(labels), "--store", str(tmp_path / "store"), "--thresholds", "0.5", "0.85",
          "--json", str(tmp_path / "q.json")])
    out = json.loads((tmp_path / "q.json").read_text())["threshold_sweep"]
    assert [r["precision"] for r in out if r["class"] == "bed"] == pytest.approx([0.5, 0.5])
    (labels / "b.npz").unlink()
    with pytest.raises(FileNotFoundError, match="b.npz is missing"):
        load_scores(labels, tmp_path / "store")
