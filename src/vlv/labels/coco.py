"""D_coco: torchvision's Mask R-CNN (ResNet-50 FPN) with MS-COCO weights from a LOCAL file.

Nothing is downloaded (`weights=None, weights_backbone=None`); `weights_path` must hold the state dict
of `maskrcnn_resnet50_fpn` (91 COCO categories), e.g. saved elsewhere with
`torch.save(maskrcnn_resnet50_fpn(weights="DEFAULT").state_dict(), path)`.
COCO category ids map to our classes; `person` scores are kept for filtering frames with people.
Same `detect` / `scores` API as our detector (`vlv.labels.detector.Detector`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torchvision.models.detection import maskrcnn_resnet50_fpn

from vlv.checkpoints import load_matching_state
from vlv.labels.detector import Detections, Instance, as_batch_tensor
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


def load_maskrcnn(weights_path: str | Path, min_size: int = 800, max_size: int = 1333) -> nn.Module:
    """Mask R-CNN with the COCO state dict at `weights_path` (clear errors for a missing/wrong file)."""
    path = Path(weights_path)
    if not path.is_file():
        raise FileNotFoundError(f"COCO Mask R-CNN weights not found: {path} (set detector.weights_path)")
    model = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=COCO_NUM_CLASSES,
                                  min_size=min_size, max_size=max_size)
    load_matching_state(model, path, "COCO Mask R-CNN weights", "maskrcnn_resnet50_fpn", wrapper="model")
    return model.eval()


class CocoDetector(nn.Module):
    """`detect(rgb) -> Detections` / `scores(rgb) -> (B, 5)` with COCO Mask R-CNN."""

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
    def detect(self, rgb: np.ndarray | torch.Tensor) -> Detections:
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
        return Detections(scores=s.astype(np.float32), masks=masks, person=np.asarray(person, np.float32))

    def scores(self, rgb: np.ndarray | torch.Tensor) -> np.ndarray:
        return self.detect(rgb).scores


def build_detector(cfg: Mapping[str, Any], checkpoint: str | Path | None = None) -> Any:
    """The detector a `detector` config names: `ours` loads `checkpoint` (from `train_detector`),
    `coco_maskrcnn` loads `cfg.weights_path`."""
    from vlv.labels.detector import load_detector

    name = cfg.get("name")
    if name == "ours":
        if checkpoint is None:
            raise ValueError("detector=ours needs the checkpoint written by train_detector")
        return load_detector(checkpoint)
    if name == "coco_maskrcnn":
        if not cfg.get("weights_path"):
            raise ValueError("detector=coco_maskrcnn needs detector.weights_path (a local COCO state dict)")
        return CocoDetector(
            cfg["weights_path"], int(cfg.get("min_size", 800)), int(cfg.get("max_size", 1333)),
            int(cfg.get("batch_size", 4)), float(cfg.get("mask_threshold", 0.5)),
            float(cfg.get("score_threshold", 0.05)), int(cfg.get("detections_per_img", 100)),
        )
    raise ValueError(f"unknown detector {name!r}; choose 'ours' or 'coco_maskrcnn'")


DETECTOR_JSON = "detector.json"
COCO_WEIGHTS = "coco_weights.pth"


def save_detector_spec(cfg: Mapping[str, Any], out_dir: str | Path) -> Path:
    """Record which detector a stage directory holds (its config), so `load_detector_dir` rebuilds it.

    COCO weights are linked (or copied) into the directory and named relative to it: the stage is keyed
    by the weights' sha256, so it is reused after the user's file moves or changes, and it must then
    still load the very weights it was keyed by."""
    import json
    import os
    import shutil

    from vlv.pipeline.inputs import write_atomic

    cfg = dict(cfg)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if cfg.get("name") == "coco_maskrcnn" and cfg.get("weights_path"):
        own = out_dir / COCO_WEIGHTS
        own.unlink(missing_ok=True)  # a resumed build links again
        try:
            os.link(cfg["weights_path"], own)
        except OSError:  # another filesystem, or links not allowed
            shutil.copyfile(cfg["weights_path"], own)
        cfg["weights_path"] = COCO_WEIGHTS
    path = out_dir / DETECTOR_JSON
    write_atomic(path, json.dumps(cfg, indent=2, sort_keys=True, default=str))
    return path


def load_detector_dir(path: str | Path) -> Any:
    """The detector of a detector-stage directory: ours from its checkpoint, or COCO Mask R-CNN from the
    local weights file its `detector.json` names. A checkpoint file path loads our detector directly."""
    import json

    path = Path(path)
    if path.is_file():
        from vlv.labels.detector import load_detector

        return load_detector(path)
    spec = path / DETECTOR_JSON
    if not spec.is_file():
        raise FileNotFoundError(f"{path} is not a detector directory: {DETECTOR_JSON} is missing")
    cfg = json.loads(spec.read_text())
    if cfg.get("weights_path"):  # relative: the copy inside the directory (absolute in older ones)
        cfg["weights_path"] = str(path / cfg["weights_path"])
    ckpts = sorted(path.glob("*.ckpt"))
    return build_detector(cfg, ckpts[0] if ckpts else None)
