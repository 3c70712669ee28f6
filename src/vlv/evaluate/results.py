"""metrics.json: the results schema every evaluated run writes (design.md section 6).

    summary.{oracle_stop,policy_stop}.{spl, spl_ci90, success, success_ci90}
    by_difficulty.{easy,medium,hard}.{oracle_stop,policy_stop}.<same four keys>
    by_class.<class name>.{oracle_stop,policy_stop}.<same four keys>
    per_episode: [{episode, house, class, difficulty, start_distance, steps,
                   oracle_stop: {success, spl, path_length, steps, failure_mode} | null,
                   policy_stop: {...} | null}, ...]
    meta: {episodes, stop, max_steps, bootstrap, ...}

Means are over episodes; the _ci90 entries are [low, high] 90% percentile-bootstrap intervals
(`vlv.evaluate.bootstrap`). A stop setting that was not measured, or a group without episodes,
has null values.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vlv.evaluate.bootstrap import bootstrap_ci
from vlv.fileio import write_atomic
from vlv.sim.classes import TARGET_CLASSES
from vlv.sim.metrics import DIFFICULTIES

MODES = ("oracle_stop", "policy_stop")
EMPTY = {"spl": None, "spl_ci90": None, "success": None, "success_ci90": None}


def _mode_summary(
    records: Sequence[Mapping[str, Any]], mode: str, resamples: int, seed: int
) -> dict[str, Any]:
    outs = [r[mode] for r in records if r.get(mode) is not None]
    if not outs or len(outs) != len(records):
        return dict(EMPTY)
    s = np.array([o["spl"] for o in outs], dtype=np.float64)
    k = np.array([o["success"] for o in outs], dtype=np.float64)
    return {
        "spl": float(s.mean()),
        "spl_ci90": list(bootstrap_ci(s, 0.90, resamples, seed)),
        "success": float(k.mean()),
        "success_ci90": list(bootstrap_ci(k, 0.90, resamples, seed)),
    }


def group_summary(
    records: Sequence[Mapping[str, Any]], resamples: int = 1000, seed: int = 0
) -> dict[str, Any]:
    """{oracle_stop: {...}, policy_stop: {...}} for a group of per-episode records."""
    return {m: _mode_summary(records, m, resamples, seed) for m in MODES}


def summarize(
    records: Sequence[Mapping[str, Any]],
    resamples: int = 1000,
    seed: int = 0,
    meta: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The whole metrics.json dict from per-episode records (see the module docstring)."""
    if len(records) == 0:
        raise ValueError("summarize: no episode records")
    by_difficulty = {
        name: group_summary([r for r in records if r["difficulty"] == name], resamples, seed)
        for name in DIFFICULTIES
    }
    by_class = {
        name: group_summary([r for r in records if r["class"] == name], resamples, seed)
        for name in TARGET_CLASSES
    }
    return {
        "summary": group_summary(records, resamples, seed),
        "by_difficulty": by_difficulty,
        "by_class": by_class,
        "per_episode": list(records),
        "meta": {"episodes": len(records), **dict(meta or {})},
    }


def write_metrics(metrics: Mapping[str, Any], out_dir: str | Path, name: str = "metrics.json") -> Path:
    """Write metrics as JSON into `out_dir` atomically (temporary name, then rename)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    write_atomic(path, json.dumps(metrics, indent=2))
    return path


def retire_metrics(path: str | Path) -> None:
    """Move an earlier run's metrics.json out of the way (to metrics.previous.json, which vlv.compare does
    not read), so that what a run returns and leaves is only ever what it evaluated itself."""
    path = Path(path)
    if path.exists():
        os.replace(path, path.with_name("metrics.previous.json"))


def read_metrics(path: str | Path) -> dict[str, Any]:
    """Load a metrics.json (or the one inside a run directory)."""
    p = Path(path)
    if p.is_dir():
        p = p / "metrics.json"
    if not p.is_file():
        raise FileNotFoundError(f"metrics file not found: {p}")
    return json.loads(p.read_text())
