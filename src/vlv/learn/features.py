"""A frozen trunk's features, computed once per frame: what a `model.trunk=frozen` learner trains on.

With the trunk fixed, the Q-network's costly part gives the same output for a frame at every update, so
the learner stage runs it once over the frame store (`store_features`) and the datasets here hand the head
those features instead of images. The head then trains at a few hundred updates a second on a CPU, which
makes the paper's 100K+ updates affordable. The features are float32, the trunk's own output in eval mode,
so a value function evaluated on images computes exactly what it was trained on.

    feats = store_features(learner.net, store_dir, views=1)        # per video (T, V, F, h, w)
    ds = FeatureQuadruples(QuadrupleDataset(store_dir, labels_dir), feats)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch.utils.data import Dataset
from tqdm.auto import tqdm

from vlv.data.datasets import QuadrupleDataset
from vlv.data.store import FrameStore
from vlv.learn.datamodule import StoreStrongDataset, _chw
from vlv.learn.nets import QNet


@torch.no_grad()
def store_features(net: QNet, store: str | Path, views: int, batch: int = 256,
                   progress: bool = True) -> list[torch.Tensor]:
    """The trunk features of every frame of a frame store, per video: float32 (T, V, F, h, w), from view 0
    (`views=1`) or the 4 views (`views=4`), with the trunk in eval mode."""
    if not net.frozen:
        raise ValueError("store_features needs a frozen trunk (model.trunk=frozen): a trained trunk changes "
                         "its features at every update")
    fs = FrameStore(store)
    if views not in (1, 4) or views > fs.views:
        raise ValueError(f"views={views} is invalid for store {fs.root} with {fs.views} views")
    was_training = net.training
    net.eval()
    out = []
    for video in tqdm(fs.videos, desc="trunk features", disable=not progress, leave=False):
        frames = fs.frames(video.name)                                # (T, V_store, H, W, 3) uint8
        parts = []
        for i in range(0, len(frames), batch):
            chunk = _chw(frames[i : i + batch, :views])               # (b, 3V, H, W) uint8
            parts.append(net.trunk_features(chunk).float().cpu())      # (b, V, F, h, w)
        out.append(torch.cat(parts))
    net.train(was_training)
    return out


class FeatureQuadruples(Dataset):
    """The quadruples of a `QuadrupleDataset` with the trunk's features of I_t and I_t+1 as `obs` and
    `next_obs`. It keeps the base's `index` and `reward` and gives `frame(v, t)`, so Monte Carlo returns
    and n-step targets (`vlv.learn.datamodule.with_returns`, `with_nstep`) wrap it as they wrap the base."""

    def __init__(self, base: QuadrupleDataset, features: list[torch.Tensor]) -> None:
        lengths = [int(t) for t in base.reader.lengths]
        if [len(f) for f in features] != lengths:
            raise ValueError(f"features cover {[len(f) for f in features]} frames per video, the store "
                             f"{lengths}")
        self.base, self.features = base, features
        self.index, self.reward = base.index, base.reward

    def __len__(self) -> int:
        return len(self.base)

    def frame(self, v: int, t: int) -> torch.Tensor:
        return self.features[v][t]

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        v, t = self.index.locate(index)
        b = self.base
        return {
            "obs": self.features[v][t],                                # (V, F, h, w)
            "next_obs": self.features[v][t + 1],
            "action": torch.tensor(int(b.action[v][t]), dtype=torch.int64),
            "action_conf": torch.tensor(float(b.action_conf[v][t]), dtype=torch.float32),
            "reward": torch.from_numpy(b.reward[v][t + 1].copy()),
            "index": torch.tensor(index, dtype=torch.int64),
        }


class FeatureStrong(Dataset):
    """A `StoreStrongDataset` with the trunk's features of each frame as `obs` (the strong learners)."""

    def __init__(self, base: StoreStrongDataset, features: list[torch.Tensor]) -> None:
        if [len(f) for f in features] != [len(s) for s in base.steps_next]:
            raise ValueError("features and the store's steps_next cover different frames")
        self.base, self.features = base, features

    def __len__(self) -> int:
        return len(self.base)

    def __getitem__(self, j: int) -> dict[str, Any]:
        i, t = self.base.index[j]
        return {"obs": self.features[i][t], "steps_next": torch.from_numpy(self.base.steps_next[i][t])}
