"""Frame filters for video ingestion: too dark, too blurred, near-duplicate, and a person hook.

The paper removes outdoor scenes and people from its YouTube frames; here a frame is dropped when
- it is too dark (mean grey level below `dark_threshold`, 0-255),
- it is too blurred (variance of the Laplacian of the grey image, at `analysis_size` px, below
  `blur_threshold`),
- it nearly duplicates the previously kept frame (mean absolute grey difference of 32 x 32
  thumbnails below `duplicate_threshold`), e.g. while the videographer stands still,
- a person detector is configured (any callable `rgb uint8 (H, W, 3) -> score` of a person
  class) and its score is at least `person_threshold`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import cv2
import numpy as np

PersonDetector = Callable[[np.ndarray], float]
DROP_REASONS: tuple[str, ...] = ("dark", "blur", "duplicate", "person")


@dataclass(frozen=True)
class FilterConfig:
    """Thresholds of the frame filters; a threshold of 0 (or None detector) disables that filter."""

    dark_threshold: float = 20.0
    blur_threshold: float = 10.0
    duplicate_threshold: float = 1.5
    person_threshold: float = 0.5
    analysis_size: int = 160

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


class FrameFilter:
    """Stateful filter for one video: call `check(rgb)` per sampled frame in order.

    `check` returns None to keep the frame (and remembers it for the duplicate test) or the drop
    reason, one of `DROP_REASONS`.
    """

    def __init__(self, cfg: FilterConfig | None = None, person_detector: PersonDetector | None = None):
        self.cfg = cfg or FilterConfig()
        self.person_detector = person_detector
        self._last: np.ndarray | None = None

    def reset(self) -> None:
        self._last = None

    def check(self, rgb: np.ndarray) -> str | None:
        c = self.cfg
        g = grey(rgb, c.analysis_size)
        if c.dark_threshold > 0 and brightness(g) < c.dark_threshold:
            return "dark"
        if c.blur_threshold > 0 and sharpness(g) < c.blur_threshold:
            return "blur"
        th = thumbnail(g)
        if (
            c.duplicate_threshold > 0
            and self._last is not None
            and float(np.abs(th - self._last).mean()) < c.duplicate_threshold
        ):
            return "duplicate"
        if self.person_detector is not None and float(self.person_detector(rgb)) >= c.person_threshold:
            return "person"
        self._last = th
        return None
