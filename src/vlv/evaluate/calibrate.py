"""Calibration of the Policy Stop criterion (supplementary S1, "Stopping Criteria").

`calibrate_stop` chooses the per-class threshold d_c of `vlv.nav.stopping.StopCriterion` that maximises
Policy Stop SPL on training episodes: it runs them once through the evaluation loop with STOP never
honoured, the agent recording every stop check, and scores every candidate d from those records
(`vlv.evaluate.outcomes.spl_by_threshold`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vlv.evaluate.loop import run_episodes
from vlv.evaluate.outcomes import spl_by_threshold
from vlv.nav.stopping import DEFAULT_D, save_thresholds
from vlv.sim.classes import TARGET_CLASSES, class_of
from vlv.sim.metrics import reference_length


def calibrate_stop(
    agent_factory: Any,
    episodes: list[Any],
    world_factory: Any,
    d_grid: Sequence[float] | np.ndarray = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0),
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
