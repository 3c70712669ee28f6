"""Goal labels r^c(I) for every frame of a frame store (paper: "Labeling Video Frames with Goals").

Reward sources (`conf/reward/*.yaml`, key `source`):
- `detector`: rewards from the detector's per-frame class scores, by one of three rules (`rule`):
  - `top_detections` (the paper's, and the default): "frames with detections with score in the top 10%
    are labeled as +1". A frame is a detection of c when its score passes `fires_at`; the threshold is
    the (1 - `quantile`) quantile of the scores of c's detections over the dataset, so a class the
    detector rarely fires on is rewarded only where it fires;
  - `fixed`: a fixed per-class threshold (`thresholds`, in class order; the paper's official code uses
    fixed Mask R-CNN score thresholds, given in conf/reward/detector.yaml);
  - `top_frames`: the `quantile` fraction of all frames with the highest scores, fired or not (a
    fixed reward rate per class; rewards frames that do not show a class seen in fewer frames);
- `true_detections`: reward 1 where the simulator says class c is visible in the frame (`visible` meta);
- `true_rewards`: reward 1 where the geodesic distance to the nearest instance of c is <= the success
  distance (`dist` meta).
The true sources need the simulator's ground truth; a store without it (real videos) raises a ValueError.
`mc_returns` turns a video's rewards into the clipped discounted returns the value learners' backups reach.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from vlv.sim.classes import NUM_CLASSES, SUCCESS_DISTANCE

SOURCES = ("detector", "true_detections", "true_rewards")
RULES = ("top_detections", "fixed", "top_frames")
_META_FOR = {"true_detections": "visible", "true_rewards": "dist"}
# The official code's fixed per-class Mask R-CNN score thresholds (bed, chair, couch, dining table, toilet).
OFFICIAL_THRESHOLDS: tuple[float, ...] = (0.970, 0.974, 0.951, 0.733, 0.706)


def mc_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """Discounted returns of each transition t -> t+1 of one video, with the clipped backup.

    rewards: (T, C) reward of each frame -> returns (T-1, C): G_t = clip(r_t+1 + gamma G_t+1, 0, 1),
    G_T-1 = 0 past the video's end (a truncated video counts as no further reward).
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    if rewards.ndim != 2 or rewards.shape[0] < 2:
        raise ValueError(f"rewards must be (T >= 2, C), got shape {rewards.shape}")
    out = np.zeros((rewards.shape[0] - 1, rewards.shape[1]), dtype=np.float64)
    g = np.zeros(rewards.shape[1])
    for t in range(rewards.shape[0] - 2, -1, -1):
        g = np.clip(rewards[t + 1] + gamma * g, 0.0, 1.0)
        out[t] = g
    return out.astype(np.float32)


def agreement(pred: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """How bool rewards `pred` (N,) agree with the true labels `truth` (N,): precision, recall, reward
    rate and the fraction of frames where they agree (0 precision or recall where nothing is there)."""
    tp = float((pred & truth).sum())
    return {"agreement": float((pred == truth).mean()), "precision": tp / max(float(pred.sum()), 1.0),
            "recall": tp / max(float(truth.sum()), 1.0), "rate": float(pred.mean())}


def _names(store: Any) -> list[str]:
    return [v.name for v in store.videos]


def top_fraction(scores: Mapping[str, np.ndarray], quantile: float) -> dict[str, np.ndarray]:
    """Per class, reward 1 for exactly round(quantile * N) frames with the highest scores over all N frames
    of all videos (ties broken by video order, then time), 0 for the rest; float32 (T, 5) per video."""
    if not 0.0 <= quantile <= 1.0:
        raise ValueError(f"reward quantile must be in [0, 1], got {quantile}")
    _, allsc = _check_scores(scores)
    k = int(round(quantile * len(allsc)))
    flat = np.zeros(allsc.shape, dtype=bool)
    for c in range(NUM_CLASSES if k > 0 else 0):
        flat[np.argsort(-allsc[:, c], kind="stable")[:k], c] = True
    return _split(flat, scores)


def _check_scores(scores: Mapping[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
    """Video names and all their scores stacked, float64 (N, 5)."""
    names = list(scores)
    arrs = [np.asarray(scores[n], dtype=np.float64) for n in names]
    for n, a in zip(names, arrs, strict=True):
        if a.ndim != 2 or a.shape[1] != NUM_CLASSES:
            raise ValueError(f"scores of video {n!r} have shape {a.shape}, expected (T, {NUM_CLASSES})")
    return names, (np.concatenate(arrs) if arrs else np.zeros((0, NUM_CLASSES)))


def _split(flat: np.ndarray, scores: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out, start = {}, 0
    for n in scores:
        t = len(scores[n])
        out[n] = flat[start : start + t].astype(np.float32)
        start += t
    return out


def detection_thresholds(scores: Mapping[str, np.ndarray], quantile: float, fires_at: float) -> list[float]:
    """Per class, the score at the top `quantile` of that class's detections (frames scoring >= `fires_at`)
    over all videos; inf for a class the detector never fires on."""
    if not 0.0 < quantile <= 1.0:
        raise ValueError(f"reward.quantile must be in (0, 1], got {quantile}")
    _, allsc = _check_scores(scores)
    out = []
    for c in range(NUM_CLASSES):
        fired = allsc[:, c][allsc[:, c] >= fires_at]
        out.append(float(np.quantile(fired, 1.0 - quantile, method="higher")) if fired.size else float("inf"))
    return out


def above_thresholds(scores: Mapping[str, np.ndarray], thresholds: Sequence[float],
                     strict: bool = False) -> dict[str, np.ndarray]:
    """Reward 1 for class c where the score is >= thresholds[c] (> with `strict`); float32 (T, 5) a video."""
    t = np.asarray(thresholds, dtype=np.float64)
    if t.shape != (NUM_CLASSES,):
        raise ValueError(f"reward.thresholds needs one value per class ({NUM_CLASSES}), "
                         f"got {list(thresholds)}")
    _, allsc = _check_scores(scores)
    flat = allsc > t if strict else allsc >= t
    return _split(flat, scores)


def top_detections(scores: Mapping[str, np.ndarray], quantile: float,
                   fires_at: float) -> dict[str, np.ndarray]:
    """The paper's rule: per class, reward the top `quantile` of its detections (`detection_thresholds`)."""
    return above_thresholds(scores, detection_thresholds(scores, quantile, fires_at))


def detector_rewards(scores: Mapping[str, np.ndarray], cfg: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Rewards from detector scores under the rule of a `reward_settings` dict."""
    rule = cfg["rule"]
    if rule == "top_detections":
        return top_detections(scores, cfg["quantile"], cfg["fires_at"])
    if rule == "fixed":
        return above_thresholds(scores, cfg["thresholds"], strict=True)
    if rule == "top_frames":
        return top_fraction(scores, cfg["quantile"])
    raise ValueError(f"reward.rule must be one of {RULES}, got {rule!r}")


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
    """Normalise a reward source name or `reward` config into a dict with every key set.

    A name takes its values from `conf/reward/<name>.yaml`; a config keeps its own. The keys a source does
    not use (a detector rule's for true rewards, and so on) come from `conf/reward/detector.yaml` and
    `conf/reward/true_rewards.yaml`, so every value has one place, the YAML."""
    cfg = reward_yaml(source) if isinstance(source, str) else dict(source)
    name = cfg.get("source")
    if name not in SOURCES:
        raise ValueError(f"unknown reward source {name!r}; choose one of {SOURCES}")
    filled = {**reward_yaml("detector"), **reward_yaml("true_rewards"), **cfg}
    out = {
        "source": name,
        "quantile": float(filled["quantile"]),
        "views": [int(v) for v in filled["views"]],
        "success_distance": float(filled["success_distance"]),
    }
    if name == "detector":
        out["rule"] = str(filled["rule"])
        if out["rule"] not in RULES:
            raise ValueError(f"reward.rule must be one of {RULES}, got {out['rule']!r}")
        out["fires_at"] = float(filled["fires_at"])
        out["thresholds"] = [float(t) for t in filled["thresholds"]]
    return out


def reward_yaml(source: str) -> dict[str, Any]:
    """`conf/reward/<source>.yaml` (the file of each reward source) as a plain dict."""
    from vlv.paths import conf_file

    if source not in SOURCES:
        raise ValueError(f"unknown reward source {source!r}; choose one of {SOURCES}")
    return conf_file("reward", source)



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
        return detector_rewards({n: scores[n] for n in _names(store)}, cfg)
    return true_labels(store, cfg["source"], cfg["success_distance"])
