"""The Policy Stop criterion (supplementary S1, "Stopping Criteria").

For every detection of the target class c with score >= tau_c (0.75), the distance to the instance
is approximated by the median depth inside its mask; the agent stops when any such distance is
<= d_c, a per-class threshold chosen on training episodes (`vlv.nav.calibrate.calibrate_stop`).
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

from vlv.sim.classes import NUM_CLASSES, TARGET_CLASSES, class_index

DEFAULT_D = 1.0  # metres, used for every class until calibrated


def class_of(label: Any) -> int:
    """A class index from an index or a class name."""
    if isinstance(label, str):
        return class_index(label)
    c = int(label)
    if not 0 <= c < NUM_CLASSES:
        raise ValueError(f"target class index must be in [0, {NUM_CLASSES}), got {label!r}")
    return c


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


def spl_by_threshold(
    probes: list[tuple[int, float, float, bool]], shortest: float, d_grid: np.ndarray
) -> np.ndarray:
    """SPL the episode would get under each threshold of `d_grid`, from its recorded stop checks.

    The stop fires at the first check whose proxy <= d; the episode then succeeds iff it was within
    the success distance at that moment, with the path length travelled so far. Never firing is a
    failure (SPL 0).
    """
    from vlv.evaluate.metrics import spl

    out = np.zeros(len(d_grid))
    for k, d in enumerate(d_grid):
        for _, proxy, path, reached in probes:
            if proxy <= d:
                out[k] = spl(reached, shortest, path)
                break
    return out


def calibrate_stop(
    agent_factory: Any,
    episodes: list[Any],
    world_factory: Any,
    d_grid: list[float] | np.ndarray = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0),
    max_steps: int = 500,
    workers: int = 1,
    out_path: str | Path | None = None,
    spl_reference: str = "nearest_instance",
) -> dict[str, float]:
    """Choose d_c per class maximising Policy Stop SPL on `episodes` (100 E_train episodes in the paper).

    Each episode runs once with STOP never honoured while the agent records every stop check
    (`agent.probes`); because the criterion does not change what the agent does before it fires,
    the outcome under every candidate d follows from that one run. Ties go to the smaller d;
    classes without episodes keep DEFAULT_D. Writes {"thresholds": ..., "spl": ...} to `out_path`.
    """
    from vlv.evaluate.loop import run_episodes
    from vlv.evaluate.metrics import reference_length

    grid = np.asarray(sorted(float(d) for d in d_grid))
    if grid.size == 0 or (grid <= 0).any():
        raise ValueError(f"calibrate_stop: d_grid must hold positive distances, got {list(d_grid)}")
    results = run_episodes(
        agent_factory,
        episodes,
        world_factory,
        workers=workers,
        stop="probe",
        max_steps=max_steps,
        probe_floor=float(grid[0]),
        desc="calibrate stop",
    )
    per_class: dict[int, list[np.ndarray]] = {}
    for r in results:
        ep = episodes[r.index]
        per_class.setdefault(class_of(ep.target), []).append(
            spl_by_threshold(r.probes, reference_length(ep.start_distance, spl_reference), grid)
        )
    thresholds = {name: DEFAULT_D for name in TARGET_CLASSES}
    table: dict[str, list[float]] = {}
    for c, rows in per_class.items():
        mean = np.mean(rows, axis=0)
        thresholds[TARGET_CLASSES[c]] = float(grid[int(np.argmax(mean))])
        table[TARGET_CLASSES[c]] = [float(v) for v in mean]
    if out_path is not None:
        save_thresholds(
            out_path, thresholds, {"d_grid": grid.tolist(), "spl": table, "episodes": len(episodes)}
        )
    return thresholds
