"""Frame filters for video ingestion: dark, blurred, near-duplicate, person and outdoor frames.

The paper uses its YouTube frames "after removing outdoor scenes and people"; here a frame is dropped
when (checks in this order, cheapest first)
- it is too dark (mean grey level below `dark_threshold`, 0-255),
- it is too blurred (variance of the Laplacian of the grey image, at `analysis_size` px, below
  `blur_threshold`),
- it nearly duplicates the previously kept frame (mean absolute grey difference of 32 x 32
  thumbnails below `duplicate_threshold`), e.g. while the videographer stands still,
- it shows a person: the COCO Mask R-CNN (`vlv.data.filters.maskrcnn`, weights from the local file
  `person_weights`, images resized to `person_min_size` px) or a configured person detector (any
  callable `rgb uint8 (H, W, 3) -> score`) scores a person at least `person_threshold`,
- it is outdoors: the Places365 ResNet-18 (`vlv.data.filters.places365`, weights from the local file
  `outdoor_weights`) puts a softmax mass of at least `outdoor_threshold` on outdoor categories.

With no weights and no detector (the default) the person and outdoor filters are off. A drop other
than `duplicate` ends the run of consecutive frames (`SEGMENT_BREAKS`), so ingestion starts a new
segment after it; the duplicate reference is then cleared, so the first frame after the gap is
judged on its own.
"""

from __future__ import annotations

import functools
import importlib
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import cv2
import numpy as np

PersonDetector = Callable[[np.ndarray], float]
DROP_REASONS: tuple[str, ...] = ("dark", "blur", "duplicate", "person", "outdoor")
# A duplicate is nearly the kept frame before it, which stands in for it, so dropping it leaves the
# transition to the next kept frame a real one; every other drop leaves a gap no transition may span.
SEGMENT_BREAKS: frozenset[str] = frozenset(DROP_REASONS) - {"duplicate"}


@dataclass(frozen=True)
class FilterConfig:
    """Thresholds of the frame filters; a threshold of 0 (or no weights / detector) disables a filter.
    `person_weights` / `outdoor_weights`: local weights files (COCO Mask R-CNN, Places365 ResNet-18)."""

    dark_threshold: float = 20.0
    blur_threshold: float = 10.0
    duplicate_threshold: float = 1.5
    person_threshold: float = 0.5
    analysis_size: int = 160
    person_weights: str | None = None
    person_min_size: int = 800  # Mask R-CNN's shorter image side (torchvision's COCO default)
    outdoor_weights: str | None = None
    outdoor_threshold: float = 0.5

    def __post_init__(self) -> None:
        for key in ("person_weights", "outdoor_weights"):
            path = getattr(self, key)
            if path and not os.path.isfile(path):
                raise FileNotFoundError(f"filters.{key}={path}: no such weights file")

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any] | None) -> FilterConfig:
        """Build from a config mapping; unknown keys raise a ValueError that names them."""
        m = dict(m or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(m) - known)
        if unknown:
            raise ValueError(f"unknown filter option(s) {unknown}; expected some of {sorted(known)}")
        return cls(**m)


def grey(rgb: np.ndarray, size: int) -> np.ndarray:
    """Grey image (uint8) with its longer side at most `size` px."""
    g = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) if rgb.ndim == 3 else rgb
    h, w = g.shape
    scale = size / max(h, w)
    if scale < 1.0:
        g = cv2.resize(g, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
    return g


def brightness(g: np.ndarray) -> float:
    """Mean grey level, 0-255."""
    return float(g.mean())


def sharpness(g: np.ndarray) -> float:
    """Variance of the Laplacian: low for blurred or featureless frames."""
    return float(cv2.Laplacian(g, cv2.CV_64F).var())


def thumbnail(g: np.ndarray) -> np.ndarray:
    """32 x 32 float32 thumbnail for near-duplicate tests."""
    return cv2.resize(g, (32, 32), interpolation=cv2.INTER_AREA).astype(np.float32)


def load_person_detector(spec: str | None) -> PersonDetector | None:
    """Import a person detector named `package.module:function` (None passes through)."""
    if spec is None or spec == "":
        return None
    if ":" not in spec:
        raise ValueError(f"person_detector {spec!r} must be 'package.module:function'")
    mod_name, fn_name = spec.split(":", 1)
    try:
        fn = getattr(importlib.import_module(mod_name), fn_name)
    except (ImportError, AttributeError) as e:
        raise ValueError(f"cannot load person_detector {spec!r}: {e}") from None
    if not callable(fn):
        raise ValueError(f"person_detector {spec!r} is not callable")
    return fn


@functools.lru_cache(maxsize=2)
def coco_person_scorer(weights: str, min_size: int, mtime_ns: int) -> PersonDetector:
    """The COCO Mask R-CNN person score of a frame, loaded once per process and weights file version
    (on the GPU when there is one)."""
    import torch  # lazy, as the two scorers' modules: ingestion workers load torch only for them

    from vlv.data.filters.maskrcnn import MaskRCNN

    det = MaskRCNN(weights, min_size=min_size, max_size=max(1333, min_size), batch_size=1)
    if torch.cuda.is_available():
        det = det.cuda()
    return lambda rgb: float(det.run(rgb)[2][0])


@functools.lru_cache(maxsize=2)
def places_outdoor_scorer(weights: str, mtime_ns: int) -> Callable[[np.ndarray], float]:
    """The Places365 outdoor mass of a frame, loaded once per process and weights file version."""
    from vlv.data.filters.places365 import SceneClassifier

    return SceneClassifier(weights).outdoor_mass


class FrameFilter:
    """Stateful filter for one video: call `check(rgb)` per sampled frame in order.

    `check` returns None to keep the frame (and remembers it for the duplicate test) or the drop
    reason, one of `DROP_REASONS`. Weights-based scorers load when the filter is made.
    """

    def __init__(self, cfg: FilterConfig | None = None, person_detector: PersonDetector | None = None):
        self.cfg = c = cfg or FilterConfig()
        self.person_detectors: list[PersonDetector] = [person_detector] if person_detector else []
        if c.person_weights and c.person_threshold > 0:
            w = c.person_weights
            self.person_detectors.append(coco_person_scorer(w, c.person_min_size, os.stat(w).st_mtime_ns))
        self.outdoor_scorer = None
        if c.outdoor_weights and c.outdoor_threshold > 0:
            w = c.outdoor_weights
            self.outdoor_scorer = places_outdoor_scorer(w, os.stat(w).st_mtime_ns)
        self._last: np.ndarray | None = None

    def reset(self) -> None:
        self._last = None

    def check(self, rgb: np.ndarray) -> str | None:
        reason, th = self._reason(rgb)
        if reason is None:
            self._last = th
        elif reason in SEGMENT_BREAKS:
            self._last = None
        return reason

    def _reason(self, rgb: np.ndarray) -> tuple[str | None, np.ndarray | None]:
        c = self.cfg
        g = grey(rgb, c.analysis_size)
        if c.dark_threshold > 0 and brightness(g) < c.dark_threshold:
            return "dark", None
        if c.blur_threshold > 0 and sharpness(g) < c.blur_threshold:
            return "blur", None
        th = thumbnail(g)
        if (
            c.duplicate_threshold > 0
            and self._last is not None
            and float(np.abs(th - self._last).mean()) < c.duplicate_threshold
        ):
            return "duplicate", th
        if any(float(d(rgb)) >= c.person_threshold for d in self.person_detectors):
            return "person", th
        if self.outdoor_scorer is not None and self.outdoor_scorer(rgb) >= c.outdoor_threshold:
            return "outdoor", th
        return None, th
