"""Action grounding and goal labels: the inverse model psi, detectors, reward sources, pseudo-labelling.

- `inverse`: `InverseModel`, `train_inverse`, `load_inverse`, `predict_actions`;
- `detector` (+ `segnet`, `detector_data`): our detector `Detector`, `train_detector`, `load_detector`,
  `evaluate_detector`; `coco`: `CocoDetector` (Mask R-CNN with local COCO weights), `build_detector`;
- `rewards`: `compute_rewards(source, store, detector)`; `pseudo`: `pseudo_label(...)`.
"""

from vlv.labels.coco import CocoDetector, build_detector
from vlv.labels.detector import (
    Detections,
    Detector,
    detection_distances,
    fit_detector,
    load_detector,
    train_detector,
)
from vlv.labels.detector_data import evaluate_detector, render_views
from vlv.labels.inverse import InverseModel, load_inverse, predict_actions, train_inverse
from vlv.labels.pseudo import pseudo_label
from vlv.labels.rewards import SOURCES, compute_rewards

__all__ = [
    "SOURCES", "CocoDetector", "Detections", "Detector", "InverseModel", "build_detector", "compute_rewards",
    "detection_distances",
    "evaluate_detector", "fit_detector", "load_detector", "load_inverse", "pseudo_label", "predict_actions",
    "render_views", "train_detector", "train_inverse",
]
