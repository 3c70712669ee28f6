"""Bootstrap confidence intervals over episodes (the paper reports 90% intervals)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def bootstrap_ci(
    values: Sequence[float] | np.ndarray, level: float = 0.90, resamples: int = 1000, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of `values`.

    Resamples the episodes with replacement `resamples` times (numpy, fixed `seed`, so the same
    values always give the same interval) and returns the (1-level)/2 and (1+level)/2 percentiles of
    the resampled means. One value gives a zero-width interval at that value.
    """
    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size == 0:
        raise ValueError("bootstrap_ci: no values (an empty group of episodes has no interval)")
    if not 0.0 < level < 1.0:
        raise ValueError(f"bootstrap_ci: level must lie in (0, 1), got {level!r}")
    if resamples < 1:
        raise ValueError(f"bootstrap_ci: resamples must be >= 1, got {resamples!r}")
    if not np.all(np.isfinite(x)):
        raise ValueError("bootstrap_ci: values must be finite")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(resamples, x.size))
    means = x[idx].mean(axis=1)
    lo, hi = np.quantile(means, [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    return float(lo), float(hi)


def paired_change_ci(
    mine: Sequence[float] | np.ndarray, theirs: Sequence[float] | np.ndarray,
    level: float = 0.90, resamples: int = 1000, seed: int = 0,
) -> tuple[float, float, float]:
    """Relative change mean(mine) / mean(theirs) - 1 of paired values, with its percentile bootstrap interval.

    `mine[i]` and `theirs[i]` are one episode under two settings (an ablation and its base on the same
    episode and seed), so the pairs are resampled together: what both settings find hard or easy cancels,
    and the interval is that of the change, not of two separate means. Returns (change, lo, hi).
    """
    a = np.asarray(mine, dtype=np.float64).ravel()
    b = np.asarray(theirs, dtype=np.float64).ravel()
    if a.size == 0 or a.size != b.size:
        raise ValueError(f"paired_change_ci: need equal, non-empty pairs, got {a.size} and {b.size} values")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("paired_change_ci: values must be finite")
    if b.mean() <= 0.0:
        raise ValueError("paired_change_ci: the reference mean must be positive")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, a.size, size=(resamples, a.size))
    ref = b[idx].mean(axis=1)
    ok = ref > 0.0                       # a resample of only zero-SPL reference episodes has no ratio
    changes = a[idx].mean(axis=1)[ok] / ref[ok] - 1.0
    lo, hi = np.quantile(changes, [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    return float(a.mean() / b.mean() - 1.0), float(lo), float(hi)
