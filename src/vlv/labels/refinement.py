"""How well discrete latent actions refine the true actions, where the true actions are known.

LAQ's argument (Chang, Gupta and Gupta, ICLR 2022): tabular Q-learning over any *refinement* of the true
action space (each latent stands for one true action; one true action may be split over several
latents) learns the same value function. A latent that mixes true actions merges what the value must keep
apart. Given the true action `a` and the latent `z` of the same transitions:

- `cond_entropy_bits`: H(A | Z) in bits; 0 exactly when the latents refine the actions, H(A) when they
  say nothing about them (`action_entropy_bits`, for scale);
- `purity`: per latent, the share of its transitions that are its majority action (None for an unused
  latent), with `support`, how many transitions it labels;
- `best_map_accuracy`: the accuracy of the best map latent -> true action, which sends each latent to its
  majority action (so it is the support-weighted mean purity); `best_map` is that map (-1: unused);
- `actions_covered`: how many true actions are the majority of at least one latent (fewer than the
  actions: the best map never predicts some action, so values that need it cannot be told apart).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def contingency(true: np.ndarray, latent: np.ndarray, n_true: int, k: int) -> np.ndarray:
    """counts (k, n_true): counts[z, a] = transitions with latent z and true action a."""
    a, z = np.asarray(true, np.int64).ravel(), np.asarray(latent, np.int64).ravel()
    if a.shape != z.shape:
        raise ValueError(f"true and latent label different numbers of transitions: {a.shape} vs {z.shape}")
    if a.size and (a.min() < 0 or a.max() >= n_true):
        raise ValueError(f"true actions must be in [0, {n_true}), got {np.unique(a).tolist()}")
    if z.size and (z.min() < 0 or z.max() >= k):
        raise ValueError(f"latents must be in [0, {k}), got {np.unique(z).tolist()}")
    counts = np.zeros((k, n_true), np.int64)
    np.add.at(counts, (z, a), 1)
    return counts


def _entropy_bits(p: np.ndarray) -> float:
    p = p[p > 0]
    return float(-(p * np.log2(p)).sum()) if p.size else 0.0


def refinement(true: np.ndarray, latent: np.ndarray, n_true: int = 3, k: int | None = None) -> dict[str, Any]:
    """The measurements above for transitions labelled `true` (N,) in [0, n_true) and `latent` (N,) in
    [0, k) (k: default the largest latent + 1)."""
    z = np.asarray(latent, np.int64).ravel()
    k = int(k) if k is not None else int(z.max()) + 1 if z.size else 1
    counts = contingency(true, z, n_true, k)                       # (K, A)
    n = int(counts.sum())
    if n == 0:
        raise ValueError("no transitions to measure the refinement on")
    support = counts.sum(1)                                        # (K,)
    p_z = support / n                                              # (K,)
    h_a_given_z = sum(float(p_z[i]) * _entropy_bits(counts[i] / support[i]) for i in range(k) if support[i])
    majority = counts.argmax(1)                                    # (K,)
    used = support > 0
    return {
        "transitions": n,
        "k": k,
        "latents_used": int(used.sum()),
        "cond_entropy_bits": round(h_a_given_z, 6),
        "action_entropy_bits": round(_entropy_bits(counts.sum(0) / n), 6),
        "best_map_accuracy": round(float(counts.max(1).sum() / n), 6),
        "purity": [round(float(counts[i].max() / support[i]), 6) if used[i] else None for i in range(k)],
        "support": support.tolist(),
        "best_map": [int(majority[i]) if used[i] else -1 for i in range(k)],
        "actions_covered": int(len(set(majority[used].tolist()))),
        "counts": counts.tolist(),                                 # rows: latent, columns: true action
    }
