"""The Policy Stop criterion (supplementary S1, "Stopping Criteria").

For every detection of the target class c with score >= tau_c (0.75), the distance to the instance
is approximated by the median depth inside its mask; the agent stops when any such distance is
<= d_c, a per-class threshold chosen on training episodes (`vlv.evaluate.calibrate.calibrate_stop`).
The hierarchical agent checks it at every view of a reasoning node, step-level policies (BC, RL)
at every step.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from vlv.sim.classes import NUM_CLASSES, TARGET_CLASSES, class_of

DEFAULT_D = 1.0  # metres, used for every class until calibrated


class StopCriterion:
    """`proxy(masks, depth, c)` = nearest confident instance's median depth; `fires(p, c)` = p <= d_c."""

    def __init__(self, thresholds: Mapping[str, float] | float = DEFAULT_D, tau: float = 0.75) -> None:
        if not 0.0 <= tau <= 1.0:
            raise ValueError(f"StopCriterion: tau must lie in [0, 1], got {tau!r}")
        self.tau = float(tau)
        if isinstance(thresholds, (int, float)):
            self.d = np.full(NUM_CLASSES, float(thresholds))
        else:
            self.d = np.full(NUM_CLASSES, DEFAULT_D)
            for name, v in thresholds.items():
                self.d[class_of(name)] = float(v)

    @property
    def thresholds(self) -> dict[str, float]:
        return {name: float(self.d[i]) for i, name in enumerate(TARGET_CLASSES)}

    def proxy(self, masks: list[tuple[Any, float, np.ndarray]], depth: np.ndarray, c: int) -> float:
        """Median depth of the nearest instance of class c detected with score >= tau (inf if none)."""
        best = math.inf
        for label, score, mask in masks:
            if class_of(label) != c or score < self.tau:
                continue
            m = np.asarray(mask, dtype=bool)
            if m.shape != depth.shape:
                raise ValueError(
                    f"StopCriterion: mask shape {m.shape} differs from depth shape {depth.shape}"
                )
            if m.any():
                best = min(best, float(np.median(depth[m])))
        return best

    def fires(self, proxy: float, c: int) -> bool:
        return bool(proxy <= self.d[c])


def save_thresholds(
    path: str | Path, thresholds: Mapping[str, float], extra: Mapping[str, Any] | None = None
) -> None:
    """Write {"thresholds": {class: d_c}, ...extra} as JSON (atomically: temporary name, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps({"thresholds": dict(thresholds), **(extra or {})}, indent=2))
    tmp.replace(path)


def load_thresholds(path: str | Path) -> dict[str, float]:
    """Read the per-class d_c written by `save_thresholds`."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"stop thresholds file not found: {path}")
    data = json.loads(path.read_text())
    if "thresholds" not in data:
        raise ValueError(f"{path}: missing key 'thresholds'")
    return {str(k): float(v) for k, v in data["thresholds"].items()}
