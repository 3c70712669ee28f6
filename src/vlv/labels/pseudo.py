"""Pseudo-labelling a frame store: a_hat = psi(I_t, I_t+1) on the front view, r^c(I) from a reward source.

Writes `<out_dir>/<video>.npz` (`action` (T-1,) int64, `action_conf` (T-1,) float32, `reward` (T, 5)
float32, `det_score` (T, 5) float32, all zeros where no detector was given) atomically, and
`<out_dir>/summary.json`: the number of actions (`n_actions`: 3 moves, or the latents used), the
predicted action distribution, the reward rate per class and, where the store has the ground truth, psi's
accuracy against the true actions (or the latents' refinement of them) and the agreement between the
detector's rewards and the `true_detections` rewards. `vlv.data.datasets.QuadrupleDataset` reads these.

With `latent_ckpt` (a `vlv.labels.latent` model) the actions are latent actions instead: each pair's
best-predicting code, the codes no pair uses dropped and the rest numbered by frequency
(`compact_codes`; `summary.json` `latent.codes` maps a label to the model's code), and `action_conf` is
the code's margin (1 - best error / second-best error).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

import numpy as np
from tqdm.auto import tqdm

from vlv.fileio import atomic_write, write_atomic
from vlv.labels.inverse import load_inverse, predict_actions
from vlv.labels.latent import assign_latents, compact_codes, load_latent
from vlv.labels.refinement import refinement
from vlv.labels.rewards import (
    RULES,
    agreement,
    compute_rewards,
    detector_rewards,
    detector_scores,
    reward_settings,
    true_labels,
)
from vlv.sim.classes import ACTIONS, NUM_CLASSES, NUM_MOVE_ACTIONS, TARGET_CLASSES

MOVES = ACTIONS[:NUM_MOVE_ACTIONS]


def _atomic_savez(path: Path, **arrays: np.ndarray) -> None:
    atomic_write(path, lambda f: np.savez(f, **arrays))  # type: ignore[arg-type]  # numpy stub


def _atomic_json(path: Path, obj: Any) -> None:
    write_atomic(path, json.dumps(obj, indent=2))


def _true_actions(store: Any, name: str, length: int) -> np.ndarray | None:
    a = store.meta(name).get("action")
    if a is None:
        return None
    a = np.asarray(a).astype(np.int64)
    if a.shape != (length - 1,):
        raise ValueError(f"video {name!r}: true actions have shape {a.shape}, expected ({length - 1},)")
    return a


def _agreement(pred: dict[str, np.ndarray], truth: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """Per class agreement, precision, recall and reward rate of `pred` rewards against `truth` rewards."""
    p = np.concatenate([pred[n] for n in truth]) > 0.5
    t = np.concatenate([truth[n] for n in truth]) > 0.5
    return {cls: agreement(p[:, c], t[:, c]) for c, cls in enumerate(TARGET_CLASSES)}


def label_actions(labels_dir: str | Path) -> tuple[str, int]:
    """Where the actions of the labels in `labels_dir` come from (`psi`, `true` or `latent`) and how many
    there are, from its summary.json (3 moves for labels written before `n_actions` was recorded)."""
    path = Path(labels_dir) / "summary.json"
    summary = json.loads(path.read_text()) if path.is_file() else {}
    return str(summary.get("action_source", "psi")), int(summary.get("n_actions", NUM_MOVE_ACTIONS))


def pseudo_label(
    store: Any,
    inverse_ckpt: str | Path | None,
    reward_cfg: str | Mapping[str, Any],
    detector: Any,
    out_dir: str | Path,
    true_actions: bool = False,
    batch_size: int = 256,
    progress: bool = True,
    latent_ckpt: str | Path | None = None,
) -> Path:
    """Label every consecutive pair and every frame of `store`; returns `out_dir`.

    `true_actions=True` copies the stored true actions (confidence 1) instead of running psi and raises a
    ValueError on a store without them; `inverse_ckpt` may then be None. `latent_ckpt` labels latent
    actions (module docstring) and needs no `inverse_ckpt`.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rcfg = reward_settings(reward_cfg)
    videos = list(store.videos)
    if not videos:
        raise ValueError(f"frame store {getattr(store, 'root', store)} has no videos to label")
    if true_actions and latent_ckpt is not None:
        raise ValueError("pseudo_label: true_actions=True and latent_ckpt are exclusive (one action source)")
    source = "true" if true_actions else "latent" if latent_ckpt is not None else "psi"
    model: Any = None
    if source == "latent":
        model = load_latent(cast(str | Path, latent_ckpt))
    elif source == "psi":
        if inverse_ckpt is None:
            raise ValueError("pseudo_label needs inverse_ckpt unless true_actions=True or latent_ckpt is set")
        model = load_inverse(inverse_ckpt)
    label = assign_latents if source == "latent" else predict_actions

    actions: dict[str, np.ndarray] = {}
    confs: dict[str, np.ndarray] = {}
    truth: dict[str, np.ndarray] = {}
    for v in tqdm(videos, desc="pseudo-label actions", disable=not progress):
        known = _true_actions(store, v.name, v.length)
        if known is not None and (known >= 0).all() and v.length > 1:
            truth[v.name] = known
        if true_actions:
            if known is None or (known < 0).any():
                raise ValueError(f"true_actions=True but video {v.name!r} has no (or unknown) true actions")
            actions[v.name], confs[v.name] = known, np.ones(v.length - 1, np.float32)
            continue
        assert model is not None  # loaded above unless true_actions
        front = store.frames(v.name)[:, 0]
        a, c = np.zeros(0, np.int64), np.zeros(0, np.float32)
        for i in range(0, v.length - 1, batch_size):  # chunks keep memory flat on long videos
            j = min(i + batch_size, v.length - 1)
            obs, nxt = np.asarray(front[i:j]), np.asarray(front[i + 1 : j + 1])
            ai, ci = label(model, obs, nxt, batch_size)
            a, c = np.concatenate([a, ai]), np.concatenate([c, ci])
        actions[v.name], confs[v.name] = a, c

    n_actions, latent_info = NUM_MOVE_ACTIONS, None
    if source == "latent":  # one numbering over the whole store: the codes used, by frequency
        names = [v.name for v in videos]
        flat, order = compact_codes(np.concatenate([actions[n] for n in names]), model.k)
        ends = np.cumsum([len(actions[n]) for n in names])[:-1]
        actions = dict(zip(names, np.split(flat, ends), strict=True))
        n_actions, latent_info = len(order), {"k": model.k, "codes": order}

    scores = detector_scores(store, detector, rcfg["views"], progress) if detector is not None else None
    rewards = compute_rewards(rcfg, store, detector, scores=scores, progress=progress)
    for v in videos:
        det = scores[v.name] if scores is not None else np.zeros((v.length, NUM_CLASSES), np.float32)
        _atomic_savez(out_dir / f"{v.name}.npz", action=actions[v.name].astype(np.int64),
                      action_conf=confs[v.name].astype(np.float32),
                      reward=rewards[v.name].astype(np.float32), det_score=det.astype(np.float32))

    all_a = np.concatenate([actions[v.name] for v in videos])
    all_r = np.concatenate([rewards[v.name] for v in videos])
    summary: dict[str, Any] = {
        "videos": len(videos),
        "frames": int(sum(v.length for v in videos)),
        "pairs": int(len(all_a)),
        "action_source": source,
        "n_actions": n_actions,
        "reward": rcfg,
        "detector": type(detector).__name__ if detector is not None else None,
        "action_distribution": {m: float((all_a == i).mean()) if len(all_a) else 0.0
                                for i, m in enumerate(MOVES if source != "latent" else
                                                      [f"z{i}" for i in range(n_actions)])},
        "reward_rate": dict(zip(TARGET_CLASSES, all_r.mean(0).tolist(), strict=True)),
    }
    if latent_info is not None:
        summary["latent"] = latent_info
    if truth and source == "latent":
        p, t = np.concatenate([actions[n] for n in truth]), np.concatenate([truth[n] for n in truth])
        ok = t < NUM_MOVE_ACTIONS
        if ok.any():
            summary["refinement"] = refinement(t[ok], p[ok], NUM_MOVE_ACTIONS, n_actions)
    if truth and source == "psi":
        p = np.concatenate([actions[n] for n in truth])
        t = np.concatenate([truth[n] for n in truth])
        cm = np.zeros((NUM_MOVE_ACTIONS, NUM_MOVE_ACTIONS), np.int64)
        ok = t < NUM_MOVE_ACTIONS
        np.add.at(cm, (t[ok], p[ok]), 1)
        summary["psi_accuracy"] = float((p[ok] == t[ok]).mean()) if ok.any() else None
        summary["psi_confusion"] = cm.tolist()  # rows: true action, columns: predicted
    if scores is not None:
        try:
            visible = true_labels(store, "true_detections")
        except ValueError:
            visible = None
        if visible is not None:  # each rule's rewards against the simulator's true visibility
            base = {**reward_settings("detector"), **{k: v for k, v in rcfg.items() if k != "source"}}
            summary["reward_quality"] = {
                rule: _agreement(detector_rewards(scores, {**base, "rule": rule}), visible) for rule in RULES}
            summary["true_visible_rate"] = dict(zip(
                TARGET_CLASSES, np.concatenate(list(visible.values())).mean(0).tolist(), strict=True))
    _atomic_json(out_dir / "summary.json", summary)
    return out_dir
