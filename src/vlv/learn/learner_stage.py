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

Labels of K latent actions (`actions=latent`, `vlv.labels.latent`; their summary.json says K) give the
dqn learner a head per latent (`n_actions=K`); td0 and mc ignore the actions; the learners that need the
robot's own moves (strong_vlv, bc) refuse them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import numpy as np

from vlv.data.datasets import QuadrupleDataset
from vlv.data.store import FrameStore
from vlv.labels.pseudo import label_actions
from vlv.learn.bc import BCSequences
from vlv.learn.datamodule import StoreStrongDataset, make_loader, with_nstep, with_returns
from vlv.learn.features import FeatureQuadruples, FeatureStrong, store_features
from vlv.learn.fit import build_learner, fit_learner
from vlv.learn.nets import QNet
from vlv.learn.strong import joint_loader
from vlv.schema import plain
from vlv.sim.classes import NUM_MOVE_ACTIONS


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
    seqs = BCSequences(frames, actions, rewards, horizon=int(model["bc_horizon"]),
                       with_stop=bool(model["with_stop"]))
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
    model = dict(plain(cfg, "model"))
    data_dir, out = Path(data_dir), Path(out)
    labels = Path(labels_dir) if labels_dir is not None else None
    image_size = FrameStore(data_dir).image_size
    views, batch, steps, workers = int(model["views"]), int(model["batch_size"]), int(model["steps"]), \
        int(model["num_workers"])
    seed = int(plain(cfg, "seed"))
    source, n_actions = label_actions(labels) if labels is not None else ("none", NUM_MOVE_ACTIONS)
    if source == "latent":  # K latent actions: K heads for Q-learning, none for V nets
        if model["name"] not in ("dqn", "td0", "mc"):
            raise ValueError(f"model={model['name']} needs labels of the robot's {NUM_MOVE_ACTIONS} moves, "
                             f"but the labels at {labels} have {n_actions} latent actions (actions=latent): "
                             "use model=dqn")
        if model["name"] == "dqn":
            model["n_actions"] = n_actions
    learner = build_learner(model, image_size=image_size)
    frozen = model.get("trunk") == "frozen"   # only value learners have the key (BC: always trained)
    if frozen:
        workers = 0  # the features are in memory: the main process serves them faster than workers would

    def features(store: Path) -> list[Any]:
        return store_features(cast(QNet, learner.net), store, views)

    def quadruples(store: Path, labels_at: Path | None) -> Any:
        ds = _quadruples(store, labels_at, views)
        return FeatureQuadruples(ds, features(store)) if frozen else ds

    def strong_frames(store: Path) -> Any:
        ds = StoreStrongDataset(store, views)
        return FeatureStrong(ds, features(store)) if frozen else ds

    def q_data(store: Path, labels_at: Path | None) -> Any:
        """Quadruples for a Double-DQN loss, with the n-step parts and the return bound when asked for."""
        ds = quadruples(store, labels_at)
        if int(model["n_step"]) > 1:
            ds = with_nstep(ds, int(model["n_step"]), float(model["gamma"]))
        return with_returns(ds, float(model["gamma"])) if model["return_bound"] else ds

    data = getattr(learner, "train_data", None)  # what the learner class learns from
    if data == "q_learning":
        loader = make_loader(q_data(data_dir, labels), batch, steps, workers, seed)
    elif data == "returns":
        ds = with_returns(quadruples(data_dir, labels), float(model["gamma"]))
        loader = make_loader(ds, batch, steps, workers, seed)
    elif data == "quadruples":
        loader = make_loader(quadruples(data_dir, labels), batch, steps, workers, seed)
    elif data == "strong":
        loader = make_loader(strong_frames(data_dir), batch, steps, workers, seed)
    elif data == "strong+q_learning":
        strong = make_loader(strong_frames(data_dir), batch, steps, workers, seed)
        q_store = Path(vlv_data_dir) if vlv_data_dir is not None else data_dir
        q_labels = Path(vlv_labels_dir) if vlv_labels_dir is not None else labels
        vlv = make_loader(q_data(q_store, q_labels), batch, steps, workers, seed + 1)
        loader = joint_loader(strong, vlv)
    elif data == "demonstrations":
        loader = make_loader(_bc_sequences(data_dir, labels, model), batch, steps, workers, seed)
    else:
        raise ValueError(f"model._target_={model['_target_']!r} declares no train_data this stage knows "
                         f"(got {data!r})")
    trainer_cfg = plain(cfg, "trainer") or {}
    return fit_learner(learner, loader, out, steps, trainer_cfg, logger=loggers if loggers else None,
                       ckpt_every=int(model["ckpt_every"]), snapshots=model["snapshots"])
