"""Regressors of a view's value from what the simulator knows about it, for the probe's ceiling.

Each regressor is the same small CNN on a 64 x 64 input: a one-hot per-pixel room-type map
(`room_maps.room_type_map`, 9 channels), a one-hot segmentation (21 channels: structure, the five
targets, the fifteen context categories) or the RGB image (3 channels, the control). It outputs
five values, one per target class, regressed (MSE) on gamma ** steps with gamma = 0.99 as the
learners (`conf/model/dqn.yaml`), where steps are the oracle's robot actions to success
(`vlv.sim.optimal.actions_to_success`: forward steps beyond 1 m plus the turns to face the
shortest path), so one view supervises every class present in its house; absent classes are left
out of the loss. Views are rendered at uniformly random navigable points with uniform yaws.

Early stopping reads a validation set of every 10th training view, never the probe's poses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from tqdm.auto import tqdm

from vlv.sim.agent import Pose
from vlv.sim.classes import CONTEXT_CLASSES, NUM_CLASSES, SEG_CONTEXT_OFFSET, TARGET_CLASSES
from vlv.sim.house import House
from vlv.sim.optimal import actions_to_success
from vlv.sim.room_maps import NUM_ROOM_LABELS, room_type_map
from vlv.sim.world import World
from vlv.studies.best_epoch import fit_best_epoch

GAMMA = 0.99
NUM_SEG = SEG_CONTEXT_OFFSET + len(CONTEXT_CLASSES)   # 21 segmentation ids
CHANNELS = {"rooms": NUM_ROOM_LABELS, "seg": NUM_SEG, "rgb": 3}


@dataclass
class ViewSet:
    """Training views: rgb (N, S, S, 3) uint8, rooms / seg (N, S, S) int8 label maps, target (N, 5)
    gamma ** steps, mask (N, 5) (class present in the house), house (N,) index into `seeds`."""

    rgb: np.ndarray
    rooms: np.ndarray
    seg: np.ndarray
    target: np.ndarray
    mask: np.ndarray
    house: np.ndarray
    seeds: list[int] = field(default_factory=list)
    split: str = ""

    def __len__(self) -> int:
        return len(self.target)


def render_view_set(houses: Sequence[House], per_house: int, seed: int, img_size: int = 64,
                    gamma: float = GAMMA, split: str = "", progress: bool = True) -> ViewSet:
    """`per_house` views at random navigable points and yaws of each house, with their labels."""
    rng = np.random.default_rng(seed)
    rgb, rooms, seg, target, mask, hidx = [], [], [], [], [], []
    bar = tqdm(houses, desc=f"training views {split}", disable=not progress, leave=False)
    for h, house in enumerate(bar):
        present = np.array([bool(house.instances(c)) for c in TARGET_CLASSES])
        with World(house, img_size) as w:
            for _ in range(per_house):
                x, y = w.grid.sample_navigable(rng)
                yaw = float(rng.uniform(0.0, 2 * math.pi))
                f = w.observe(Pose(x, y, yaw))
                rgb.append(f.rgb)
                rooms.append(room_type_map(house, f.depth, x, y, yaw))
                seg.append(np.clip(f.seg, 0, NUM_SEG - 1).astype(np.int8))
                steps = [actions_to_success(w.grid, x, y, yaw, c) if present[c] else math.inf
                         for c in range(NUM_CLASSES)]
                target.append([gamma ** s if math.isfinite(s) else 0.0 for s in steps])
                mask.append(present)
                hidx.append(h)
    return ViewSet(np.stack(rgb), np.stack(rooms), np.stack(seg), np.asarray(target, dtype=np.float32),
                   np.stack(mask), np.asarray(hidx), [h.seed for h in houses], split)


def encode(inputs: str, x: torch.Tensor) -> torch.Tensor:
    """The network input (B, C, S, S) float: one-hot label maps (B, S, S) or RGB (B, 3, S, S) uint8."""
    if inputs == "rgb":
        return x.float() / 255.0 - 0.5
    return F.one_hot(x.long(), CHANNELS[inputs]).permute(0, 3, 1, 2).float()


class ViewRegressor(nn.Module):
    """Four stride-2 3x3 convolutions (64 -> 4 px), then two linear layers to five sigmoid values.
    No global pooling: where in the image a room or object appears (left, right, far) matters."""

    def __init__(self, in_ch: int, width: int = 32) -> None:
        super().__init__()
        w = width
        self.features = nn.Sequential(
            nn.Conv2d(in_ch, w, 3, 2, 1), nn.BatchNorm2d(w), nn.ReLU(),
            nn.Conv2d(w, 2 * w, 3, 2, 1), nn.BatchNorm2d(2 * w), nn.ReLU(),
            nn.Conv2d(2 * w, 2 * w, 3, 2, 1), nn.BatchNorm2d(2 * w), nn.ReLU(),
            nn.Conv2d(2 * w, 4 * w, 3, 2, 1), nn.BatchNorm2d(4 * w), nn.ReLU(),
        )
        self.head = nn.Sequential(nn.Flatten(), nn.LazyLinear(128), nn.ReLU(), nn.Dropout(0.2),
                                  nn.Linear(128, NUM_CLASSES))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.head(self.features(x)))


def _inputs_of(views: ViewSet, inputs: str) -> torch.Tensor:
    if inputs == "rgb":
        return torch.from_numpy(views.rgb).permute(0, 3, 1, 2).contiguous()
    return torch.from_numpy(views.rooms if inputs == "rooms" else views.seg)


def _loss(net: nn.Module, inputs: str, x: torch.Tensor, y: torch.Tensor, m: torch.Tensor) -> torch.Tensor:
    err = (net(encode(inputs, x)) - y) ** 2
    return (err * m).sum() / m.sum().clamp(min=1.0)


def fit_regressor(views: ViewSet, inputs: str, epochs: int = 12, batch: int = 64, lr: float = 1e-3,
                  seed: int = 0, progress: bool = True) -> tuple[ViewRegressor, dict[str, Any]]:
    """Train a ViewRegressor on `views`' `inputs`; keep the epoch with the lowest validation loss
    (every 10th view held out). Returns the net (eval mode) and a record of the fit."""
    if inputs not in CHANNELS:
        raise ValueError(f"unknown inputs {inputs!r}; expected one of {tuple(CHANNELS)}")
    torch.manual_seed(seed)
    x_all = _inputs_of(views, inputs)
    y_all, m_all = torch.from_numpy(views.target), torch.from_numpy(views.mask.astype(np.float32))
    val = np.arange(len(views)) % 10 == 9
    tr_idx, va_idx = np.flatnonzero(~val), np.flatnonzero(val)
    net = ViewRegressor(CHANNELS[inputs])
    net(encode(inputs, x_all[:2]))          # materialise the lazy layer before the optimiser sees it
    vb = torch.from_numpy(va_idx)
    fit = fit_best_epoch(
        net, lambda b: _loss(net, inputs, x_all[b], y_all[b], m_all[b]),
        lambda: float(_loss(net, inputs, x_all[vb], y_all[vb], m_all[vb])),
        tr_idx, maximize=False, epochs=epochs, batch=batch, lr=lr, seed=seed, desc=f"fit {inputs}",
        progress=progress)
    info = {"train_views": int(len(tr_idx)), "val_views": int(len(va_idx)), "epochs": epochs,
            "best_epoch": fit.epoch, "val_mse": round(fit.score, 6),
            "val_history": [round(v, 6) for v in fit.history], "fit_cpu_s": round(fit.cpu_s, 1)}
    return net, info


class RegressorValueFunction:
    """A trained ViewRegressor as a probe value function. The room-type input is computed per view
    from the view's depth, its pose and the bound world's floor plan (`needs_frames`, `bind`)."""

    views = 1

    def __init__(self, net: ViewRegressor, inputs: str) -> None:
        self.net = net.eval()
        self.inputs = inputs
        self.needs_frames = inputs != "rgb"
        self.needs_poses = inputs == "rooms"
        self.world: Any = None

    def bind(self, world: Any) -> None:
        self.world = world

    @torch.no_grad()
    def values(self, images: torch.Tensor, classes: torch.Tensor, poses: np.ndarray | None = None,
               depth: np.ndarray | None = None, seg: np.ndarray | None = None) -> torch.Tensor:
        """(B,) values of the target class for images (B, 3, S, S) uint8 and, per input, their frames."""
        if self.inputs == "rgb":
            x = torch.as_tensor(images)
        elif self.inputs == "seg":
            if seg is None:
                raise ValueError("the segmentation regressor needs seg=(B, S, S)")
            x = torch.from_numpy(np.clip(np.asarray(seg), 0, NUM_SEG - 1).astype(np.int8))
        else:
            if depth is None or poses is None or self.world is None:
                raise ValueError("the room-type regressor needs bind(world), depth and poses")
            maps = [room_type_map(self.world.house, d, float(p[0]), float(p[1]), float(p[2]))
                    for d, p in zip(depth, poses, strict=True)]
            x = torch.from_numpy(np.stack(maps))
        out = self.net(encode(self.inputs, x))
        cls = torch.as_tensor(classes).long().view(-1, 1)
        return out.gather(1, cls).squeeze(1)
