"""D_coco plumbing: Mask R-CNN weights from a local file (a random init the test saves), the COCO ->
our-class mapping, and clear errors for missing or wrong weight files. Nothing is downloaded."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from torchvision.models.detection import maskrcnn_resnet50_fpn

from vlv.data.filters.maskrcnn import COCO_NUM_CLASSES, load_maskrcnn, map_coco_output
from vlv.labels.coco import CocoDetector, build_detector
from vlv.sim.classes import NUM_CLASSES, class_index

CONF = Path(__file__).resolve().parents[1] / "conf" / "detector"


@pytest.fixture(scope="module")
def coco_weights(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    model = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=COCO_NUM_CLASSES)
    path = tmp_path_factory.mktemp("coco") / "maskrcnn_random.pt"
    torch.save(model.state_dict(), path)
    return path


def test_coco_ids_map_to_our_classes() -> None:
    h = w = 4
    masks = torch.zeros(5, 1, h, w)
    masks[0, 0, :2] = 0.9   # the bed's mask: the top half
    masks[3, 0, :, :1] = 0.7
    out = {"labels": torch.tensor([65, 62, 1, 70, 3]), "scores": torch.tensor([0.9, 0.4, 0.8, 0.6, 0.99]),
           "masks": masks}
    scores, insts, person = map_coco_output(out)
    expect = np.zeros(NUM_CLASSES, np.float32)
    expect[class_index("bed")], expect[class_index("chair")], expect[class_index("toilet")] = 0.9, 0.4, 0.6
    np.testing.assert_allclose(scores, expect)
    assert person == pytest.approx(0.8)  # people are reported, not mapped to a target class
    bed, chair, toilet = class_index("bed"), class_index("chair"), class_index("toilet")
    assert [(c, round(s, 2)) for c, s, _ in insts] == [(bed, 0.9), (toilet, 0.6), (chair, 0.4)]
    assert insts[0][2].sum() == 8 and insts[1][2].sum() == 4 and insts[2][2].sum() == 0  # car (3) dropped


def test_maskrcnn_runs_with_local_weights(coco_weights: Path) -> None:
    cfg = OmegaConf.load(CONF / "coco_maskrcnn.yaml")
    cfg.weights_path, cfg.min_size, cfg.max_size = str(coco_weights), 64, 64
    cfg.score_threshold, cfg.detections_per_img = 0.0, 10
    det = build_detector(OmegaConf.to_container(cfg))
    assert isinstance(det, CocoDetector)
    rgb = np.random.default_rng(0).integers(0, 255, (3, 48, 48, 3), dtype=np.uint8)
    d = det.detect(rgb)
    assert d.scores.shape == (3, NUM_CLASSES) and d.scores.dtype == np.float32
    assert ((d.scores >= 0) & (d.scores <= 1)).all()
    assert len(d.masks) == 3 and d.person.shape == (3,)
    for insts in d.masks:
        for c, s, m in insts:
            assert 0 <= c < NUM_CLASSES and m.shape == (48, 48) and m.dtype == bool
            assert s <= d.scores[d.masks.index(insts), c] + 1e-6
    np.testing.assert_allclose(det.scores(rgb), d.scores)  # deterministic in eval mode


def test_missing_or_wrong_weights_fail_clearly(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="COCO Mask R-CNN weights not found"):
        load_maskrcnn(tmp_path / "none.pt")
    wrong = tmp_path / "wrong.pt"
    torch.save({"backbone.body.conv1.weight": torch.zeros(1)}, wrong)
    with pytest.raises(ValueError, match="not a maskrcnn_resnet50_fpn state dict"):
        load_maskrcnn(wrong)
    with pytest.raises(ValueError, match="weights_path"):
        build_detector({"name": "coco_maskrcnn", "weights_path": None})
    with pytest.raises(ValueError, match="unknown detector"):
        build_detector({"name": "yolo"})


def test_a_detector_directory_keeps_its_weights_after_the_users_file_moves(coco_weights: Path,
                                                                          tmp_path: Path) -> None:
    """The detector stage is keyed by the weights' sha256, so it is reused after the user's file moves:
    the directory then loads its own link or copy of those weights."""
    from vlv.labels.coco import load_detector_dir, save_detector_spec

    user = tmp_path / "mine.pt"
    user.write_bytes(coco_weights.read_bytes())
    cfg = {**OmegaConf.to_container(OmegaConf.load(CONF / "coco_maskrcnn.yaml")), "weights_path": str(user),
           "min_size": 64, "max_size": 64, "score_threshold": 0.0}
    save_detector_spec(cfg, tmp_path / "stage")
    rgb = np.random.default_rng(1).integers(0, 255, (2, 48, 48, 3), dtype=np.uint8)
    before = load_detector_dir(tmp_path / "stage").scores(rgb)
    user.rename(tmp_path / "moved.pt")
    np.testing.assert_allclose(load_detector_dir(tmp_path / "stage").scores(rgb), before)
