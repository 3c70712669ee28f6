"""Goal labels r^c(I) for every frame of a frame store (paper: "Labeling Video Frames with Goals").

Reward sources (`conf/reward/*.yaml`, key `source`):
- `detector`: frames whose detector score for class c is in the top `quantile` fraction of all frames of
  the dataset get reward 1 for c (paper: top 10%);
- `true_detections`: reward 1 where the simulator says class c is visible in the frame (`visible` meta);
- `true_rewards`: reward 1 where the geodesic distance to the nearest instance of c is <= the success
  distance (`dist` meta).
The true sources need the simulator's ground truth; a store without it (real videos) raises a ValueError.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from vlv.sim.classes import NUM_CLASSES, SUCCESS_DISTANCE

SOURCES = ("detector", "true_detections", "true_rewards")
_META_FOR = {"true_detections": "visible", "true_rewards": "dist"}


def _names(store: Any) -> list[str]:
    return [v.name for v in store.videos]


def top_fraction(scores: Mapping[str, np.ndarray], quantile: float) -> dict[str, np.ndarray]:
    """Per class, reward 1 for exactly round(quantile * N) frames with the highest scores over all N frames
    of all videos (ties broken by video order, then time), 0 for the rest; float32 (T, 5) per video."""
    if not 0.0 <= quantile <= 1.0:
        raise ValueError(f"reward quantile must be in [0, 1], got {quantile}")
    names = list(scores)
    if not names:
        return {}
    arrs = [np.asarray(scores[n], dtype=np.float64) for n in names]
    for n, a in zip(names, arrs, strict=True):
        if a.ndim != 2 or a.shape[1] != NUM_CLASSES:
            raise ValueError(f"scores of video {n!r} have shape {a.shape}, expected (T, {NUM_CLASSES})")
    allsc = np.concatenate(arrs)  # (N, 5)
    n_total = len(allsc)
    k = int(round(quantile * n_total))
    flat = np.zeros_like(allsc, dtype=np.float32)
    if k > 0:
        for c in range(NUM_CLASSES):
            order = np.argsort(-allsc[:, c], kind="stable")
            flat[order[:k], c] = 1.0
    out, start = {}, 0
    for n, a in zip(names, arrs, strict=True):
        out[n] = flat[start : start + len(a)]
        start += len(a)
    return out


def detector_scores(
    store: Any, detector: Any, views: Sequence[int] = (0,), progress: bool = True
) -> dict[str, np.ndarray]:
    """Detector scores float32 (T, 5) per video: the maximum over the listed views of each frame."""
    if detector is None:
        raise ValueError("reward source 'detector' needs a detector (got None)")
    out = {}
    for v in tqdm(store.videos, desc="detector scores", disable=not progress, leave=False):
        frames = store.frames(v.name)
        for view in views:
            if not 0 <= view < frames.shape[1]:
                raise ValueError(f"reward view {view} out of range: video {v.name!r} has "
                                 f"{frames.shape[1]} view(s)")
        s = np.max([detector.scores(np.asarray(frames[:, view])) for view in views], axis=0)
        out[v.name] = s.astype(np.float32)
    return out


def true_labels(store: Any, source: str, success_distance: float = SUCCESS_DISTANCE) -> dict[str, np.ndarray]:
    """Rewards from the simulator's ground truth (`true_detections` or `true_rewards`)."""
    key = _META_FOR.get(source)
    if key is None:
        raise ValueError(f"{source!r} is not a ground-truth reward source; those are {tuple(_META_FOR)}")
    out = {}
    for v in store.videos:
        meta = store.meta(v.name)
        if key not in meta:
            raise ValueError(
                f"reward source {source!r} needs the simulator's ground truth {key!r}, but video {v.name!r} "
                f"of {getattr(store, 'root', store)} has none (real videos carry no ground truth; "
                f"use reward=detector)"
            )
        a = np.asarray(meta[key])
        if a.shape != (v.length, NUM_CLASSES):
            raise ValueError(f"video {v.name!r}: meta {key!r} has shape {a.shape}, expected ({v.length}, 5)")
        r = a.astype(bool) if source == "true_detections" else a <= success_distance
        out[v.name] = r.astype(np.float32)
    return out


def reward_settings(source: str | Mapping[str, Any]) -> dict[str, Any]:
    """Normalise a reward source name or `reward` config into a dict with every key set."""
    cfg = {"source": source} if isinstance(source, str) else dict(source)
    name = cfg.get("source")
    if name not in SOURCES:
        raise ValueError(f"unknown reward source {name!r}; choose one of {SOURCES}")
    return {
        "source": name,
        "quantile": float(cfg.get("quantile", 0.10)),
        "views": [int(v) for v in cfg.get("views", [0])],
        "success_distance": float(cfg.get("success_distance", SUCCESS_DISTANCE)),
    }


def compute_rewards(
    source: str | Mapping[str, Any],
    store: Any,
    detector: Any = None,
    scores: Mapping[str, np.ndarray] | None = None,
    progress: bool = True,
) -> dict[str, np.ndarray]:
    """Rewards float32 (T, 5) per video of `store` from a source name or `reward` config.

    For `detector`, precomputed `scores` (per video (T, 5)) may be passed instead of running the detector.
    """
    cfg = reward_settings(source)
    if cfg["source"] == "detector":
        if scores is None:
            scores = detector_scores(store, detector, cfg["views"], progress)
        missing = set(_names(store)) - set(scores)
        if missing:
            raise ValueError(f"detector scores missing for videos {sorted(missing)[:5]}")
        return top_fraction({n: scores[n] for n in _names(store)}, cfg["quantile"])
    return true_labels(store, cfg["source"], cfg["success_distance"])
