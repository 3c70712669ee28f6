"""The one-step inverse model psi(I_t, I_t+1) -> a_t (paper: "Action grounding").

A ResNet-18 trunk (shared weights) encodes both frames; the feature maps are stacked on channels and
go through 2 conv layers and 2 FC layers to 3 logits (forward, left, right), trained with cross-entropy
on interaction data with true actions. `train_inverse` holds out whole videos (episodes) for validation.
"""

from __future__ import annotations

import json
import os
import pickle
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import lightning.pytorch as pl
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from torch.utils.data import DataLoader, Subset
from torchmetrics.classification import MulticlassAccuracy, MulticlassConfusionMatrix

from vlv.data.datasets import PairDataset
from vlv.data.parallel import loader_context
from vlv.data.tensors import to_chw
from vlv.labels.trunk import Normalize, ResNetTrunk, load_trunk_weights
from vlv.sim.classes import ACTIONS, NUM_MOVE_ACTIONS

if TYPE_CHECKING:
    from lightning.fabric.utilities.data import AttributeDict

CKPT_NAME = "inverse.ckpt"


class InverseModel(pl.LightningModule):
    """psi: uint8 frames (B,3,H,W) x 2 -> logits (B, 3) over forward / left / right."""

    if TYPE_CHECKING:  # save_hyperparameters() fills an AttributeDict (Lightning types any mapping)
        @property
        def hparams(self) -> AttributeDict: ...

    def __init__(
        self,
        trunk_layers: int = 3,
        width: int = 32,
        conv_channels: int = 128,
        fc_hidden: int = 256,
        pool: int = 4,
        lr: float = 1e-3,
        weight_decay: float = 1e-4,
        pretrained_path: str | None = None,
        channels_last: bool = False,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        self.normalize = Normalize()
        self.trunk = ResNetTrunk(trunk_layers, width)
        if pretrained_path:
            load_trunk_weights(self.trunk, pretrained_path)
        c = self.trunk.out_channels
        self.head = nn.Sequential(
            nn.Conv2d(2 * c, conv_channels, 3, padding=1, bias=False),
            nn.BatchNorm2d(conv_channels),
            nn.ReLU(inplace=True),
            nn.Conv2d(conv_channels, conv_channels, 3, padding=1, bias=False),
            nn.BatchNorm2d(conv_channels),
            nn.ReLU(inplace=True),
            nn.AdaptiveAvgPool2d(pool),  # any image size -> pool x pool, keeping where things moved
            nn.Flatten(),
            nn.Linear(conv_channels * pool * pool, fc_hidden),
            nn.ReLU(inplace=True),
            nn.Linear(fc_hidden, NUM_MOVE_ACTIONS),
        )
        if channels_last:  # NHWC convolutions: 1.2x per training step on the 2-core CPU
            self.to(memory_format=torch.channels_last)
        self.val_acc = MulticlassAccuracy(num_classes=NUM_MOVE_ACTIONS, average="micro")
        self.val_confusion = MulticlassConfusionMatrix(num_classes=NUM_MOVE_ACTIONS)
        self.last_val: dict[str, Any] = {}

    def forward(self, obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        b = obs.shape[0]
        x = self.normalize(torch.cat([to_chw(obs), to_chw(next_obs)], 0))  # (2B,3,H,W), one trunk pass
        if self.hparams.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        f = self.trunk(x)
        f = torch.cat([f[:b], f[b:]], dim=1)  # (B, 2C, h, w): feature maps stacked on channels
        return self.head(f)

    def _step(self, batch: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        logits = self(batch["obs"], batch["next_obs"])
        return F.cross_entropy(logits, batch["action"]), logits

    def training_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        loss, logits = self._step(batch)
        acc = (logits.argmax(1) == batch["action"]).float().mean()
        self.log_dict({"train/loss": loss, "train/acc": acc}, prog_bar=True, batch_size=len(logits))
        return loss

    def validation_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> None:
        loss, logits = self._step(batch)
        self.val_acc.update(logits, batch["action"])
        self.val_confusion.update(logits, batch["action"])
        self.log("val/loss", loss, batch_size=len(logits))

    def on_validation_epoch_end(self) -> None:
        acc = self.val_acc.compute()
        cm = self.val_confusion.compute()
        self.log("val/acc", acc, prog_bar=True)
        for i, a in enumerate(ACTIONS[:NUM_MOVE_ACTIONS]):  # per-class recall: the confusion matrix rows
            self.log(f"val/recall_{a}", cm[i, i].float() / cm[i].sum().clamp(min=1))
        self.last_val = {"acc": float(acc), "confusion": cm.cpu().tolist()}
        self.val_acc.reset()
        self.val_confusion.reset()

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay)


def labelled_pairs(pairs: PairDataset, videos: Sequence[str]) -> Subset:
    """The pairs of `videos` whose true action is a move (unknown (-1) and STOP are left out)."""
    wanted = set(videos)
    idx: list[int] = []
    for v, name in enumerate(pairs.reader.names):
        if name in wanted:
            act = pairs.actions[v]
            moves = np.flatnonzero((act >= 0) & (act < NUM_MOVE_ACTIONS))
            idx += (int(pairs.index.offsets[v]) + moves).tolist()
    return Subset(pairs, idx)


def split_videos(names: Sequence[str], val_fraction: float, seed: int) -> tuple[list[str], list[str]]:
    """Hold out whole videos (episodes), never single frames: (train names, validation names)."""
    names = sorted(names)
    if len(names) < 2:
        raise ValueError(f"need at least 2 videos to hold one out for validation, got {len(names)}")
    if not 0.0 < val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in (0, 1), got {val_fraction}")
    order = np.random.default_rng(seed).permutation(len(names))
    n_val = min(len(names) - 1, max(1, round(val_fraction * len(names))))
    val = sorted(names[i] for i in order[:n_val])
    return [n for n in names if n not in set(val)], val


def _video_names(store: Any) -> list[str]:
    return [v.name if hasattr(v, "name") else v[0] for v in store.videos]


def build_inverse(cfg: Mapping[str, Any]) -> InverseModel:
    """An untrained InverseModel from the `inverse` config group."""
    keys = ("trunk_layers", "width", "conv_channels", "fc_hidden", "pool", "lr", "weight_decay",
            "pretrained_path", "channels_last")
    return InverseModel(**{k: cfg[k] for k in keys if k in cfg})


def train_inverse(
    store: Any,
    cfg: Mapping[str, Any],
    trainer_cfg: Mapping[str, Any] | None,
    out_dir: str | Path,
    logger: Any = None,
) -> Path:
    """Train psi on the store's true actions; returns `<out_dir>/inverse.ckpt` (written atomically).

    Also writes `<out_dir>/inverse_metrics.json` (held-out accuracy and confusion matrix, rows = truth).
    `cfg` keys: steps, batch, lr, val_fraction, seed, view, num_workers and the model keys of `build_inverse`.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    seed = int(cfg["seed"])
    pl.seed_everything(seed, workers=True, verbose=False)
    train_names, val_names = split_videos(_video_names(store), float(cfg["val_fraction"]), seed)
    view = int(cfg["view"])
    pairs = PairDataset(store, view=view)
    if all((a < 0).all() for a in pairs.actions):
        raise ValueError(f"frame store {getattr(store, 'root', store)} has no true actions to train psi on")
    train_ds, val_ds = labelled_pairs(pairs, train_names), labelled_pairs(pairs, val_names)
    if len(train_ds) == 0 or len(val_ds) == 0:
        raise ValueError(f"no labelled pairs to train on (train {len(train_ds)}, validation {len(val_ds)})")
    batch, workers = int(cfg["batch"]), int(cfg["num_workers"])
    train_dl = DataLoader(train_ds, batch_size=batch, shuffle=True, drop_last=len(train_ds) > batch,
                          num_workers=workers, persistent_workers=workers > 0,
                          multiprocessing_context=loader_context(workers))
    val_dl = DataLoader(val_ds, batch_size=max(batch, 64), num_workers=workers,
                        multiprocessing_context=loader_context(workers))
    model = build_inverse(cfg)
    targs = dict(trainer_cfg or {})
    targs.setdefault("enable_progress_bar", True)
    if logger is None:
        logger = pl.loggers.CSVLogger(str(out_dir), name="inverse_logs")
    trainer = pl.Trainer(
        max_steps=int(cfg["steps"]),
        max_epochs=-1,
        check_val_every_n_epoch=int(cfg["val_every_n_epochs"]),
        logger=logger,
        enable_checkpointing=False,
        enable_model_summary=False,
        default_root_dir=str(out_dir),
        **targs,
    )
    t0 = time.perf_counter()
    trainer.fit(model, train_dl, val_dl)
    seconds = time.perf_counter() - t0
    trainer.validate(model, val_dl, verbose=False)
    tmp = out_dir / f".{CKPT_NAME}.tmp"
    trainer.save_checkpoint(str(tmp))
    ckpt = out_dir / CKPT_NAME
    os.replace(tmp, ckpt)
    metrics = {
        "val_acc": model.last_val.get("acc"),
        "confusion": model.last_val.get("confusion"),
        "actions": list(ACTIONS[:NUM_MOVE_ACTIONS]),
        "train_pairs": len(train_ds),
        "val_pairs": len(val_ds),
        "val_videos": val_names,
        "steps": int(trainer.global_step),
        "train_seconds": round(seconds, 1),
    }
    tmpj = out_dir / ".inverse_metrics.json.tmp"
    tmpj.write_text(json.dumps(metrics, indent=2))
    os.replace(tmpj, out_dir / "inverse_metrics.json")
    return ckpt


def load_inverse(path: str | Path, map_location: str | torch.device = "cpu") -> InverseModel:
    """Load a checkpoint written by `train_inverse`, in eval mode; clear errors for bad paths/contents."""
    path = Path(path)
    if path.is_dir():
        path = path / CKPT_NAME
    if not path.is_file():
        raise FileNotFoundError(f"inverse model checkpoint not found: {path}")
    try:
        model = InverseModel.load_from_checkpoint(str(path), map_location=map_location, weights_only=True,
                                                  pretrained_path=None)
    except (KeyError, RuntimeError, TypeError, EOFError, OSError, pickle.UnpicklingError) as e:
        raise ValueError(f"{path} is not a compatible inverse model checkpoint: {e}") from e
    return model.eval()


def _as_tensor(x: np.ndarray | torch.Tensor) -> torch.Tensor:
    return x if isinstance(x, torch.Tensor) else torch.from_numpy(np.array(x))  # copy: memmaps are read-only


@torch.no_grad()
def predict_actions(
    model: InverseModel,
    obs: np.ndarray | torch.Tensor,
    next_obs: np.ndarray | torch.Tensor,
    batch_size: int = 256,
) -> tuple[np.ndarray, np.ndarray]:
    """Batched psi: uint8 (N,3,H,W) or (N,H,W,3) pairs -> (action int64 (N,), confidence float32 (N,))."""
    if len(obs) != len(next_obs):
        raise ValueError(f"obs and next_obs differ in length: {len(obs)} vs {len(next_obs)}")
    model.eval()
    device = next(model.parameters()).device
    actions, confs = [], []
    for i in range(0, len(obs), batch_size):
        a = _as_tensor(obs[i : i + batch_size]).to(device)
        b = _as_tensor(next_obs[i : i + batch_size]).to(device)
        p = model(a, b).softmax(1)
        c, act = p.max(1)
        actions.append(act.cpu().numpy())
        confs.append(c.cpu().numpy())
    if not actions:
        return np.zeros(0, np.int64), np.zeros(0, np.float32)
    return np.concatenate(actions).astype(np.int64), np.concatenate(confs).astype(np.float32)
