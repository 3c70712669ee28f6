"""D_coco: torchvision's Mask R-CNN (ResNet-50 FPN) with MS-COCO weights from a LOCAL file, as a detector.

The model, its loading and the COCO -> our-class mapping are `vlv.data.filters.maskrcnn` (ingestion's people
filter uses them too); `CocoDetector` gives it the `detect` / `scores` API of our detector
(`vlv.labels.detector.Detector`). `build_detector` and `load_detector_dir` rebuild either detector from
a `detector` config or a detector-stage directory.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from vlv.data.filters.maskrcnn import MaskRCNN
from vlv.fileio import write_atomic
from vlv.labels.detector import Detections, load_detector


class CocoDetector(MaskRCNN):
    """`detect(rgb) -> Detections` / `scores(rgb) -> (B, 5)` with COCO Mask R-CNN."""

    def detect(self, rgb: np.ndarray | torch.Tensor) -> Detections:
        scores, masks, person = self.run(rgb)
        return Detections(scores=scores, masks=masks, person=person)

    def scores(self, rgb: np.ndarray | torch.Tensor) -> np.ndarray:
        return self.detect(rgb).scores


def build_detector(cfg: Mapping[str, Any], checkpoint: str | Path | None = None) -> Any:
    """The detector a `detector` config names: `ours` loads `checkpoint` (from `train_detector`),
    `coco_maskrcnn` loads `cfg.weights_path`."""
    name = cfg.get("name")
    if name == "ours":
        if checkpoint is None:
            raise ValueError("detector=ours needs the checkpoint written by train_detector")
        return load_detector(checkpoint)
    if name == "coco_maskrcnn":
        if not cfg.get("weights_path"):
            raise ValueError("detector=coco_maskrcnn needs detector.weights_path (a local COCO state dict)")
        return CocoDetector(
            cfg["weights_path"], int(cfg["min_size"]), int(cfg["max_size"]),
            int(cfg["batch_size"]), float(cfg["mask_threshold"]),
            float(cfg["score_threshold"]), int(cfg["detections_per_img"]),
        )
    raise ValueError(f"unknown detector {name!r}; choose 'ours' or 'coco_maskrcnn'")


DETECTOR_JSON = "detector.json"
COCO_WEIGHTS = "coco_weights.pth"


def save_detector_spec(cfg: Mapping[str, Any], out_dir: str | Path) -> Path:
    """Record which detector a stage directory holds (its config), so `load_detector_dir` rebuilds it.

    COCO weights are linked (or copied) into the directory and named relative to it: the stage is keyed
    by the weights' sha256, so it is reused after the user's file moves or changes, and it must then
    still load the very weights it was keyed by."""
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
    path = Path(path)
    if path.is_file():
        return load_detector(path)
    spec = path / DETECTOR_JSON
    if not spec.is_file():
        raise FileNotFoundError(f"{path} is not a detector directory: {DETECTOR_JSON} is missing")
    cfg = json.loads(spec.read_text())
    if cfg.get("weights_path"):  # relative: the copy inside the directory (absolute in older ones)
        cfg["weights_path"] = str(path / cfg["weights_path"])
    ckpts = sorted(path.glob("*.ckpt"))
    return build_detector(cfg, ckpts[0] if ckpts else None)
