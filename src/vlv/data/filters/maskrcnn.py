"""torchvision's Mask R-CNN (ResNet-50 FPN) with MS-COCO weights from a LOCAL file, and its outputs in
our classes.

Nothing is downloaded (`weights=None, weights_backbone=None`); `weights_path` must hold the state dict
of `maskrcnn_resnet50_fpn` (91 COCO categories), e.g. saved elsewhere with
`torch.save(maskrcnn_resnet50_fpn(weights="DEFAULT").state_dict(), path)`.
COCO category ids map to our classes; `person` scores are kept for filtering frames with people.

Two packages use it, so it lives in the lower one: ingestion's people filter (`vlv.data.filters`) scores
frames with `MaskRCNN.run`, and `vlv.labels.coco.CocoDetector` (D_coco) gives it our detector's API.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torchvision.models.detection import maskrcnn_resnet50_fpn
from torchvision.models.detection.mask_rcnn import MaskRCNN as TorchvisionMaskRCNN

from vlv.checkpoints import load_matching_state
from vlv.data.tensors import as_batch_tensor
from vlv.sim.classes import NUM_CLASSES, class_index

COCO_NUM_CLASSES = 91  # torchvision's COCO label space (background + 90 ids, some unused)
COCO_TO_OURS: dict[int, int] = {
    65: class_index("bed"),
    62: class_index("chair"),
    63: class_index("couch"),
    67: class_index("dining_table"),
    70: class_index("toilet"),
}
COCO_PERSON = 1
Instance = tuple[int, float, np.ndarray]  # (class index 0..4, score, bool mask H x W)


def map_coco_output(out: Mapping[str, torch.Tensor], mask_threshold: float = 0.5,
                    score_threshold: float = 0.0) -> tuple[np.ndarray, list[Instance], float]:
    """One image's Mask R-CNN output (`labels`, `scores`, `masks` (N,1,H,W)) -> our class scores (5,)
    (max over detections of the class, 0 if none), instances `(class, score, bool mask)` and the person
    score."""
    labels = out["labels"].cpu().numpy().astype(np.int64)
    scores = out["scores"].cpu().numpy().astype(np.float32)
    masks = out["masks"].cpu().numpy() if "masks" in out else None
    cls_scores = np.zeros(NUM_CLASSES, np.float32)
    insts: list[Instance] = []
    person = 0.0
    for i, (lab, s) in enumerate(zip(labels, scores, strict=True)):
        if lab == COCO_PERSON:
            person = max(person, float(s))
        c = COCO_TO_OURS.get(int(lab))
        if c is None or s < score_threshold:
            continue
        cls_scores[c] = max(cls_scores[c], float(s))
        if masks is not None:
            insts.append((c, float(s), masks[i, 0] >= mask_threshold))
    insts.sort(key=lambda inst: -inst[1])
    return cls_scores, insts, person


def load_maskrcnn(weights_path: str | Path, min_size: int = 800,
                  max_size: int = 1333) -> TorchvisionMaskRCNN:
    """Mask R-CNN with the COCO state dict at `weights_path` (clear errors for a missing/wrong file)."""
    path = Path(weights_path)
    if not path.is_file():
        raise FileNotFoundError(f"COCO Mask R-CNN weights not found: {path} (set detector.weights_path)")
    model = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=COCO_NUM_CLASSES,
                                  min_size=min_size, max_size=max_size)
    load_matching_state(model, path, "COCO Mask R-CNN weights", "maskrcnn_resnet50_fpn", wrapper="model")
    return model.eval()


class MaskRCNN(nn.Module):
    """COCO Mask R-CNN from a local weights file; `run(rgb) -> (scores (B, 5), instances, person (B,))`."""

    def __init__(self, weights_path: str | Path, min_size: int = 800, max_size: int = 1333,
                 batch_size: int = 4, mask_threshold: float = 0.5, score_threshold: float = 0.05,
                 detections_per_img: int = 100) -> None:
        super().__init__()
        self.model = load_maskrcnn(weights_path, min_size, max_size)
        self.model.roi_heads.score_thresh = float(score_threshold)
        self.model.roi_heads.detections_per_img = int(detections_per_img)
        self.batch_size, self.mask_threshold = int(batch_size), float(mask_threshold)

    @property
    def device(self) -> torch.device:
        return next(self.model.parameters()).device

    @torch.no_grad()
    def run(self, rgb: np.ndarray | torch.Tensor) -> tuple[np.ndarray, list[list[Instance]], np.ndarray]:
        """Per image: our class scores float32 (B, 5), instances `(class, score, bool mask)` and the
        person score float32 (B,), for a batch of uint8 images."""
        x = as_batch_tensor(rgb)
        scores, masks, person = [], [], []
        for i in range(0, len(x), self.batch_size):
            imgs = [im.to(self.device).float() / 255.0 for im in x[i : i + self.batch_size]]
            for out in self.model(imgs):
                s, m, p = map_coco_output(out, self.mask_threshold)
                scores.append(s)
                masks.append(m)
                person.append(p)
        s = np.stack(scores) if scores else np.zeros((0, NUM_CLASSES), np.float32)
        return s.astype(np.float32), masks, np.asarray(person, np.float32)
