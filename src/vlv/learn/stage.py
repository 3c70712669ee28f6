"""The learner stage of the pipeline: the run's `model` trained on the frame store (and its labels).

`train_value_learner(cfg, data_dir, labels_dir, out)` picks the data each learner needs:

| model      | data                                                                          |
| ---------- | ----------------------------------------------------------------------------- |
| dqn, td0   | `QuadrupleDataset(store, labels)` (pseudo-labelled actions and rewards)        |
| dqn        | with `return_bound: true`, the same with Monte Carlo returns (`with_returns`)  |
| dqn        | with `n_step: n > 1`, the same with n-step targets' parts (`with_nstep`)       |
| mc         | the same with Monte Carlo returns (`with_returns`)                             |
| strong     | `StoreStrongDataset(store)`: frames with their ground-truth `steps_next`       |
| strong_vlv | both of the above, one batch of each per step (`joint_loader`); its quadruples |
|            | get the n-step parts and returns as dqn's do                                  |
| bc         | `BCSequences` from the labels' actions and rewards                             |

and writes `<out>/value.ckpt` (or `<out>/bc.ckpt`), resuming from `<out>/checkpoints/last.ckpt`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from vlv.data.datasets import QuadrupleDataset
from vlv.data.store import FrameStore
from vlv.learn.bc import BCSequences
from vlv.learn.datamodule import StoreStrongDataset, make_loader, with_nstep, with_returns
from vlv.learn.fit import build_learner, fit_learner
from vlv.learn.strong import joint_loader


def _plain(cfg: Any, key: str, default: Any = None) -> Any:
    v = OmegaConf.select(cfg, key, default=default) if isinstance(cfg, DictConfig) else cfg.get(key, default)
    return OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v


def _quadruples(data_dir: Path, labels_dir: Path | None, views: int) -> Any:
    if labels_dir is None:
        raise ValueError("this learner needs pseudo-labels: the labels stage's directory is missing")
    return QuadrupleDataset(data_dir, labels_dir, views="pano" if views == 4 else "front")


def _bc_sequences(data_dir: Path, labels_dir: Path | None, model: dict[str, Any]) -> Any:
    if labels_dir is None:
        raise ValueError("behaviour cloning needs pseudo-labels: the labels stage's directory is missing")
    store = FrameStore(data_dir)
    frames, actions, rewards = [], [], []
    for v in store.videos:
        path = Path(labels_dir) / f"{v.name}.npz"
        if not path.is_file():
            raise FileNotFoundError(f"labels for video {v.name!r} missing: {path}")
        with np.load(path) as z:
            actions.append(z["action"].astype(np.int64))
            rewards.append(z["reward"].astype(np.float32))
        frames.append(np.asarray(store.frames(v.name)[:, 0]))
    seqs = BCSequences(frames, actions, rewards, horizon=int(model.get("bc_horizon", 20)),
                       with_stop=bool(model.get("with_stop", True)))
    if len(seqs) == 0:
        raise ValueError(f"behaviour cloning has no demonstration: no reward onset in the labels at "
                         f"{labels_dir} (the detector fired on no frame above reward.fires_at; a barely "
                         "trained detector, as at scale=tiny, may never reach it)")
    return seqs


def train_value_learner(cfg: Any, data_dir: str | Path, labels_dir: str | Path | None, out: str | Path,
                        loggers: Any = None, vlv_data_dir: str | Path | None = None,
                        vlv_labels_dir: str | Path | None = None) -> Path:
    """Train `cfg.model` on the store at `data_dir`; returns the checkpoint written under `out`.

    `strong_vlv` takes its Q-learning stream from `vlv_data_dir`/`vlv_labels_dir` (pseudo-labelled V_yt,
    as in the paper) when given, else from `data_dir`/`labels_dir`.
    """
    model = dict(_plain(cfg, "model"))
    name = str(model["name"])
    data_dir, out = Path(data_dir), Path(out)
    labels = Path(labels_dir) if labels_dir is not None else None
    image_size = FrameStore(data_dir).image_size
    views = int(model.get("views", 1))
    batch = int(model.get("batch_size", 16))
    steps = int(model.get("steps", 1000))
    workers = int(model.get("num_workers", 0))
    seed = int(_plain(cfg, "seed", 0))
    gamma = float(model.get("gamma", 0.99))
    n_step, bound = int(model.get("n_step", 1)), bool(model.get("return_bound", False))

    def q_data(store: Path, labels_at: Path | None) -> Any:
        """Quadruples for a Double-DQN loss, with the n-step parts and the return bound when asked for."""
        ds = _quadruples(store, labels_at, views)
        if n_step > 1:
            ds = with_nstep(ds, n_step, gamma)
        return with_returns(ds, gamma) if bound else ds

    if name == "dqn":
        loader = make_loader(q_data(data_dir, labels), batch, steps, workers, seed)
    elif name == "mc":
        ds = with_returns(_quadruples(data_dir, labels, views), gamma)
        loader = make_loader(ds, batch, steps, workers, seed)
    elif name == "td0":
        loader = make_loader(_quadruples(data_dir, labels, views), batch, steps, workers, seed)
    elif name == "strong":
        loader = make_loader(StoreStrongDataset(data_dir, views), batch, steps, workers, seed)
    elif name == "strong_vlv":
        strong = make_loader(StoreStrongDataset(data_dir, views), batch, steps, workers, seed)
        q_store = Path(vlv_data_dir) if vlv_data_dir is not None else data_dir
        q_labels = Path(vlv_labels_dir) if vlv_labels_dir is not None else labels
        vlv = make_loader(q_data(q_store, q_labels), batch, steps, workers, seed + 1)
        loader = joint_loader(strong, vlv)
    elif name == "bc":
        loader = make_loader(_bc_sequences(data_dir, labels, model), batch, steps, workers, seed)
    else:
        raise ValueError(f"unknown model.name {name!r} for the learner stage")
    learner = build_learner(model, image_size=image_size)
    trainer_cfg = _plain(cfg, "trainer", {}) or {}
    return fit_learner(learner, loader, out, steps, trainer_cfg, logger=loggers if loggers else None,
                       ckpt_every=int(model.get("ckpt_every", 500)), snapshots=model.get("snapshots") or ())
