"""Bootstrap intervals (the paper reports 90%): over episodes, and over training seeds and episodes."""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from typing import TypeVar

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


# ------------------------------------------------------------------ two levels: training seeds x episodes
# A table row rests on S trained models (seeds) evaluated on E episodes, the same E at every seed. Its
# uncertainty has two sources: which episodes were drawn and how training went. Resampling the S*E values
# as if independent leaves out the second, so the two-level bootstrap below draws S seeds and E episodes
# with replacement in each resample and averages the crossed cells (a missing cell is left out).
K = TypeVar("K", bound=Hashable)                 # an episode key
ByDraw = Mapping[int, Mapping[K, float]]   # seed -> episode key -> value


def seed_episode_matrix(by_seed: ByDraw[K], episodes: Sequence[K] | None = None
                        ) -> tuple[np.ndarray, list[int], list[K]]:
    """(S, E) float matrix of `by_seed` (NaN where a seed lacks an episode), with its seeds and episodes."""
    seeds = sorted(by_seed)
    keys = list(episodes) if episodes is not None else sorted(
        {k for v in by_seed.values() for k in v}, key=repr)
    m = np.full((len(seeds), len(keys)), np.nan)
    col = {k: j for j, k in enumerate(keys)}
    for i, s in enumerate(seeds):
        for k, v in by_seed[s].items():
            if k in col:
                m[i, col[k]] = float(v)
    if not np.isfinite(m[~np.isnan(m)]).all():
        raise ValueError("two-level bootstrap: values must be finite")
    return m, seeds, keys


def _draws(shape: tuple[int, int], resamples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    if resamples < 1:
        raise ValueError(f"bootstrap: resamples must be >= 1, got {resamples!r}")
    rng = np.random.default_rng(seed)
    s, e = shape
    return rng.integers(0, s, size=(resamples, s)), rng.integers(0, e, size=(resamples, e))


def _crossed(m: np.ndarray, si: np.ndarray, ei: np.ndarray) -> np.ndarray:
    """(R, S, E) cells of each resample: the drawn seeds' rows crossed with the drawn episodes' columns."""
    return m[si[:, :, None], ei[:, None, :]]


def two_level_ci(by_seed: ByDraw[K], level: float = 0.90, resamples: int = 1000,
                 seed: int = 0) -> tuple[float, float, float]:
    """Mean over every (seed, episode) value and its two-level percentile bootstrap interval.

    Each resample draws the seeds and the episodes with replacement (the same episode draw at every seed,
    as every seed evaluated the same episodes) and averages the values of the crossed cells. One seed gives
    `bootstrap_ci`'s episode-only interval in distribution. Returns (mean, lo, hi).
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"bootstrap: level must lie in (0, 1), got {level!r}")
    m, _, _ = seed_episode_matrix(by_seed)
    if m.size == 0 or np.isnan(m).all():
        raise ValueError("two_level_ci: no values (an empty group of episodes has no interval)")
    si, ei = _draws(m.shape, resamples, seed)
    cells = _crossed(m, si, ei)
    ok = ~np.isnan(cells).all(axis=(1, 2))       # a resample of only missing cells has no mean
    means = np.nanmean(cells[ok], axis=(1, 2))
    lo, hi = np.quantile(means, [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    return float(np.nanmean(m)), float(lo), float(hi)


def two_level_paired_change_ci(mine: ByDraw[K], theirs: ByDraw[K], level: float = 0.90, resamples: int = 1000,
                               seed: int = 0) -> tuple[float, float, float, int, int]:
    """Relative change of `mine` against `theirs` on the (seed, episode) cells both have, with its two-level
    paired interval: each resample draws seeds and episodes once and applies the draw to both sides, so what
    is hard for both, and a seed whose episodes are hard for both, cancels. Seeds pair by number (the same
    seed of each method); an unmatched seed or episode is left out.
    Returns (change, lo, hi, seeds, episodes): the last two say how many distinct of each it rests on.
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"bootstrap: level must lie in (0, 1), got {level!r}")
    common = sorted(set(mine) & set(theirs))
    keys = sorted({k for s in common for k in mine[s] if k in theirs[s]}, key=repr)
    if not common or not keys:
        raise ValueError("two_level_paired_change_ci: the two sides share no (seed, episode) value")
    a, _, _ = seed_episode_matrix({s: mine[s] for s in common}, keys)
    b, _, _ = seed_episode_matrix({s: theirs[s] for s in common}, keys)
    both = ~(np.isnan(a) | np.isnan(b))
    a, b = np.where(both, a, 0.0), np.where(both, b, 0.0)
    if b.sum() <= 0.0:
        raise ValueError("two_level_paired_change_ci: the reference mean must be positive")
    si, ei = _draws(a.shape, resamples, seed)
    num, den = _crossed(a, si, ei).sum(axis=(1, 2)), _crossed(b, si, ei).sum(axis=(1, 2))
    ok = den > 0.0
    changes = num[ok] / den[ok] - 1.0
    lo, hi = np.quantile(changes, [(1.0 - level) / 2.0, (1.0 + level) / 2.0])
    n_eps = int(both.any(axis=0).sum())
    return float(a.sum() / b.sum() - 1.0), float(lo), float(hi), len(common), n_eps
