"""Our detector: trained on rendered views with true masks, it scores frames showing a class above frames
without it, returns instance masks, and round-trips through its checkpoint."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tests.test_labels_helpers import SIZE, detector_views, trained_detector  # noqa: F401 (fixture)
from vlv.labels.detector import (
    Detections,
    Detector,
    detection_distances,
    fit_detector,
    instances_from_probs,
    load_detector,
    pixel_class_weights,
)
from vlv.labels.detector_data import present_classes, score_detector, seg_to_labels
from vlv.labels.segnet import build_segnet
from vlv.sim.classes import NUM_CLASSES, class_index, seg_id


def test_seg_ids_map_to_detector_labels() -> None:
    seg = np.array([[0, seg_id("bed"), seg_id("toilet"), seg_id("sink"), seg_id("rug")]], np.int16)
    np.testing.assert_array_equal(seg_to_labels(seg), [[0, 1, 5, 0, 0]])


def test_instances_are_connected_components_of_the_confident_class_map() -> None:
    probs = np.zeros((NUM_CLASSES + 1, 20, 20), np.float32)
    probs[0] = 1.0
    chair = class_index("chair") + 1
    for sl in ((slice(2, 6), slice(2, 6)), (slice(10, 15), slice(12, 18))):  # two separate chairs
        probs[0][sl], probs[chair][sl] = 0.1, 0.9
    probs[0][0, 19], probs[chair][0, 19] = 0.1, 0.9  # a single pixel: below min_area
    insts = instances_from_probs(probs, threshold=0.5, min_area=4)
    assert sorted((c, round(s, 3), int(m.sum())) for c, s, m in insts) == [(1, 0.9, 16), (1, 0.9, 30)]


def test_detector_scores_frames_with_a_class_above_frames_without() -> None:
    det = load_detector(trained_detector())
    rgb, lab = detector_views(n_images=48, seed=99)  # held-out views: another seed
    scores = det.scores(rgb)
    assert scores.shape == (len(rgb), NUM_CLASSES) and scores.dtype == np.float32
    present = present_classes(lab)
    gaps = []
    for c in range(NUM_CLASSES):
        pos, neg = scores[present[:, c], c], scores[~present[:, c], c]
        if len(pos) >= 3 and len(neg) >= 3:
            assert pos.mean() > neg.mean(), (c, pos.mean(), neg.mean())
            gaps.append(pos.mean() - neg.mean())
    assert len(gaps) >= 3  # the fixture house has bed, chair, dining table and toilet
    assert sorted(gaps)[-2] > 0.3, gaps  # at least two classes are told apart by a wide margin
    report = score_detector(det, rgb, lab)
    assert report["mAP"] > 0.6, report
    dets = det.detect(rgb)
    np.testing.assert_allclose(dets.scores, scores, rtol=1e-5)
    assert len(dets.masks) == len(rgb)
    found = [any(k == c for k, _, _ in dets.masks[b]) for b in range(len(rgb)) for c in range(NUM_CLASSES)
             if present[b, c]]
    assert np.mean(found) > 0.5  # most visible objects get an instance mask
    for insts in dets.masks:
        for k, s, m in insts:
            assert 0 <= k < NUM_CLASSES and 0.0 <= s <= 1.0 and m.dtype == bool and m.shape == (SIZE, SIZE)


def test_detect_accepts_both_layouts_and_rejects_float() -> None:
    det = load_detector(trained_detector())
    rgb, _ = detector_views()
    a = det.scores(rgb[:4])
    b = det.scores(torch.from_numpy(rgb[:4]).permute(0, 3, 1, 2))
    np.testing.assert_allclose(a, b, rtol=1e-5)
    np.testing.assert_allclose(det.scores(rgb[0]), a[:1], rtol=1e-5)  # one image is a batch of one
    with pytest.raises(ValueError, match="uint8"):
        det.scores(rgb[:2].astype(np.float32))


def test_checkpoint_overrides_and_errors(tmp_path) -> None:
    det = load_detector(trained_detector(), mask_threshold=0.99)
    assert isinstance(det, Detector) and det.mask_threshold == 0.99
    with pytest.raises(FileNotFoundError, match="detector checkpoint not found"):
        load_detector(tmp_path / "missing.ckpt")
    junk = tmp_path / "junk.ckpt"
    junk.write_bytes(b"\x00" * 10)
    with pytest.raises(ValueError, match="not a compatible detector"):
        load_detector(junk)
    with pytest.raises(ValueError, match="unknown detector overrides"):
        load_detector(trained_detector(), colour="red")


def test_fit_validates_its_inputs(tmp_path) -> None:
    rgb, lab = detector_views()
    with pytest.raises(ValueError, match="labels shape"):
        fit_detector(rgb, lab[:, :10], {"steps": 1}, tmp_path)
    with pytest.raises(ValueError, match="labels must be in"):
        fit_detector(rgb, lab + 6, {"steps": 1}, tmp_path)


@pytest.mark.parametrize("arch", ["unet", "lraspp"])
def test_segnets_give_full_resolution_logits(arch: str) -> None:
    net = build_segnet(arch, width=8, depth=2).eval()
    with torch.no_grad():
        assert net(torch.randn(2, 3, 48, 48)).shape == (2, NUM_CLASSES + 1, 48, 48)
    with pytest.raises(ValueError, match="unknown detector arch"):
        build_segnet("yolo")


def test_detection_distances_use_the_median_depth_inside_confident_masks() -> None:
    depth = np.tile(np.arange(10, dtype=np.float32), (10, 1))  # depth = column index
    left, right = np.zeros((10, 10), bool), np.zeros((10, 10), bool)
    left[:, 1:4], right[:, 6:9] = True, True  # medians 2 and 7
    chair, bed = class_index("chair"), class_index("bed")
    dets = Detections(np.zeros((1, NUM_CLASSES), np.float32),
                      [[(chair, 0.9, right), (chair, 0.8, left), (bed, 0.5, left)]])
    d = detection_distances(dets, depth, min_score=0.75)
    assert d[0, chair] == 2.0 and np.isinf(d[0, bed])  # nearest confident chair; the bed is below tau
    with pytest.raises(ValueError, match="depth has"):
        detection_distances(dets, np.stack([depth, depth]))


def test_class_weights_follow_pixel_frequency() -> None:
    lab = np.zeros((1, 10, 10), np.uint8)
    lab[0, 0, :4] = 1  # 4% bed, 1% chair, no other target
    lab[0, 1, 0] = 2
    w = pixel_class_weights(lab, power=0.5, cap=9.0)
    assert w[0] == 1.0 and w[1] == pytest.approx((0.95 / 0.04) ** 0.5) and w[2] == 9.0  # sqrt(95) > 9: capped
    assert w[3:] == [9.0, 9.0, 9.0]  # absent classes get the cap
