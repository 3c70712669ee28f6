"""Data for the value learners: quadruple datasets held in memory, Monte Carlo returns, loaders.

Every dataset here yields the same dict items as `vlv.data.datasets.QuadrupleDataset`:
`obs` uint8 (C, H, W), `action` int64 in {FORWARD, LEFT, RIGHT}, `next_obs` uint8 (C, H, W),
`reward` float32 (5,) = r^c(next_obs), plus `video` and `t` (int64) that locate the transition.
`VideoQuadruples` keeps each video's frames once (obs and next_obs are views into them).

Loaders sample with replacement for exactly `steps * batch_size` items, so one "epoch" is the whole
run and `max_steps` ends it; a run resumed from `last.ckpt` keeps its global step.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence, Sized
from typing import Any, cast

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, RandomSampler

from vlv.data.parallel import loader_context
from vlv.data.store import FrameStore
from vlv.labels.rewards import mc_returns
from vlv.sim.classes import NUM_CLASSES, NUM_MOVE_ACTIONS


def _chw(frames: np.ndarray | torch.Tensor) -> torch.Tensor:
    """uint8 (T, C, H, W), (T, H, W, 3) or (T, V, H, W, 3) -> uint8 tensor (T, 3V, H, W)."""
    if not torch.is_tensor(frames):
        a = np.asarray(frames)
        frames = a if a.flags.writeable else a.copy()  # memory maps of the store are read-only
    x = torch.as_tensor(frames)
    if x.dtype != torch.uint8:
        raise ValueError(f"frames must be uint8, got {x.dtype}")
    if x.ndim == 5 and x.shape[-1] == 3:                      # (T, V, H, W, 3): views on channels
        t, v, h, w, _ = x.shape
        return x.permute(0, 1, 4, 2, 3).reshape(t, 3 * v, h, w).contiguous()
    if x.ndim == 4 and x.shape[-1] == 3 and x.shape[1] != 3:  # (T, H, W, 3)
        return x.permute(0, 3, 1, 2).contiguous()
    if x.ndim == 4 and x.shape[1] % 3 == 0:
        return x.contiguous()
    raise ValueError(f"frames must be (T,C,H,W), (T,H,W,3) or (T,V,H,W,3) uint8, got {tuple(x.shape)}")


class VideoQuadruples(Dataset):
    """All consecutive-frame quadruples of a list of videos, in memory.

    frames[i]: (T_i, ...) uint8 (see `_chw`); actions[i]: (T_i - 1,) ints in [0, n_actions) (the 3 moves,
    or K latent actions); rewards[i]: (T_i, 5)
    reward of each frame. `gamma` set: items also carry `return` (5,), the Monte Carlo return.
    `extra[key][i]`: per-frame arrays (T_i, ...) added to items by the transition's first frame
    (e.g. `steps_next` (T, 3, 5) for the strong learner).
    """

    def __init__(
        self,
        frames: Sequence[Any],
        actions: Sequence[Any],
        rewards: Sequence[Any],
        gamma: float | None = None,
        extra: Mapping[str, Sequence[Any]] | None = None,
        n_actions: int = NUM_MOVE_ACTIONS,
    ) -> None:
        if not (len(frames) == len(actions) == len(rewards)):
            raise ValueError(f"frames, actions and rewards list different numbers of videos: "
                             f"{len(frames)}, {len(actions)}, {len(rewards)}")
        self.frames = [_chw(f) for f in frames]
        self.actions, self.rewards, self.returns = [], [], []
        for i, (f, a, r) in enumerate(zip(self.frames, actions, rewards, strict=True)):
            a = torch.as_tensor(np.asarray(a), dtype=torch.long)
            r = torch.as_tensor(np.asarray(r, dtype=np.float32))
            if a.shape != (len(f) - 1,):
                raise ValueError(f"video {i}: actions must be ({len(f) - 1},), got {tuple(a.shape)}")
            if len(a) and (int(a.min()) < 0 or int(a.max()) >= n_actions):
                raise ValueError(f"video {i}: actions must be in [0, {n_actions}), "
                                 f"got {a.unique().tolist()}")
            if r.shape != (len(f), NUM_CLASSES):
                raise ValueError(f"video {i}: rewards must be ({len(f)}, {NUM_CLASSES}), "
                                 f"got {tuple(r.shape)}")
            self.actions.append(a)
            self.rewards.append(r)
            if gamma is not None and len(f) >= 2:
                self.returns.append(torch.from_numpy(mc_returns(r.numpy(), gamma)))
        self.extra = {k: [torch.as_tensor(np.asarray(x)) for x in v] for k, v in (extra or {}).items()}
        for k, v in self.extra.items():
            if len(v) != len(self.frames):
                raise ValueError(f"extra[{k!r}] lists {len(v)} videos, expected {len(self.frames)}")
        self.index = [(i, t) for i, f in enumerate(self.frames) for t in range(len(f) - 1)]
        self.gamma = gamma

    def __len__(self) -> int:
        return len(self.index)

    def locate(self, j: int) -> tuple[int, int]:
        """(video, t) of item j."""
        return self.index[j]

    def frame(self, v: int, t: int) -> torch.Tensor:
        """Frame t of video v as items give `obs` (for n-step targets, `with_nstep`)."""
        return self.frames[v][t]

    def video_rewards(self, v: int) -> np.ndarray:
        """(T, 5) rewards of video v."""
        return self.rewards[v].numpy()

    def __getitem__(self, j: int) -> dict[str, torch.Tensor]:
        i, t = self.index[j]
        item = {
            "obs": self.frames[i][t], "action": self.actions[i][t], "next_obs": self.frames[i][t + 1],
            "reward": self.rewards[i][t + 1], "video": torch.tensor(i), "t": torch.tensor(t),
        }
        if self.returns:
            item["return"] = self.returns[i][t]
        for k, v in self.extra.items():
            item[k] = v[i][t]
        return item


class _PerVideo(Dataset):
    """The items of a quadruple dataset with something added that is computed once per video from its
    rewards (`_compute`, cached) and added to each item (`_add`). `locate(j) -> (video, t)` finds item
    j's transition and `rewards_of(video) -> (T, 5)` that video's rewards."""

    def __init__(self, base: Dataset, locate: Callable[[int], tuple[int, int]],
                 rewards_of: Callable[[int], Any]) -> None:
        self.base, self.locate, self.rewards_of = base, locate, rewards_of
        self._cache: dict[int, Any] = {}

    def _compute(self, rewards: np.ndarray) -> Any:
        raise NotImplementedError

    def _add(self, item: dict[str, torch.Tensor], v: int, t: int, per_video: Any) -> None:
        raise NotImplementedError

    def __len__(self) -> int:
        return len(self.base)  # type: ignore[arg-type]

    def __getitem__(self, j: int) -> dict[str, torch.Tensor]:
        item = dict(self.base[j])
        v, t = self.locate(j)
        if v not in self._cache:
            self._cache[v] = self._compute(np.asarray(self.rewards_of(v)))
        self._add(item, v, t, self._cache[v])
        return item


class WithReturns(_PerVideo):
    """Adds `return` (5,) (the Monte Carlo return, `mc_returns`) to the items of a quadruple dataset.

    `with_returns(dataset, gamma)` fills in `locate` and `rewards_of` for `VideoQuadruples` and for
    `vlv.data.datasets.QuadrupleDataset` (its `index.locate` and `reward` arrays).
    """

    def __init__(self, base: Dataset, locate: Callable[[int], tuple[int, int]],
                 rewards_of: Callable[[int], Any], gamma: float) -> None:
        super().__init__(base, locate, rewards_of)
        self.gamma = float(gamma)

    def _compute(self, rewards: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(mc_returns(rewards, self.gamma))

    def _add(self, item: dict[str, torch.Tensor], v: int, t: int, per_video: torch.Tensor) -> None:
        item["return"] = per_video[t]


def _locate_and_rewards(
    dataset: Dataset, what: str
) -> tuple[Callable[[int], tuple[int, int]], Callable[[int], Any]]:
    """`locate(j) -> (video, t)` and `rewards_of(video) -> (T, 5)` of a quadruple dataset: a
    `VideoQuadruples`, a `_PerVideo` wrapper of one, or a `vlv.data.datasets.QuadrupleDataset` (its
    `index.locate` and `reward` arrays). `what` names the use in the error for any other dataset."""
    if isinstance(dataset, VideoQuadruples):
        return dataset.locate, dataset.video_rewards
    if isinstance(dataset, _PerVideo):                       # e.g. n-step items, with returns as well
        return dataset.locate, dataset.rewards_of
    index, rewards = getattr(dataset, "index", None), getattr(dataset, "reward", None)
    if index is None or not hasattr(index, "locate") or rewards is None:
        raise ValueError(f"cannot {what} for {type(dataset).__name__}: it needs per-video rewards and an "
                         "index that locates (video, t)")
    return index.locate, rewards.__getitem__


def with_returns(dataset: Dataset, gamma: float) -> Dataset:
    """The dataset with Monte Carlo returns in its items (what the `mc` learner trains on)."""
    return WithReturns(dataset, *_locate_and_rewards(dataset, "compute Monte Carlo returns"), gamma)


def nstep_parts(rewards: np.ndarray, n: int, gamma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The n-step target of every transition t -> t+1 of one video, in parts, with the clipped backup.

    rewards: (T, C) reward of each frame. Returns `partial` (T-1, C), `discount` (T-1, C) and `ahead`
    (T-1,) int, so that y_t = clip(partial_t + discount_t * Q(I_{t+ahead_t}), 0, 1) unrolls the 1-step
    target y = clip(r_t+1 + gamma * Q(I_t+1), 0, 1) `ahead = min(n, T-1-t)` times (a video's end cuts it
    short). With 0/1 rewards the unrolled clip is exact: a first reward frame k <= ahead steps on gives
    y = gamma^(k-1) (and discount 0); none gives y = gamma^ahead * Q(I_{t+ahead}). Rewards in (0, 1)
    are summed, discounted, before the clip (no reward of 1 in the window).
    """
    r = np.asarray(rewards, dtype=np.float64)
    if r.ndim != 2 or r.shape[0] < 2:
        raise ValueError(f"rewards must be (T >= 2, C), got shape {r.shape}")
    if n < 1:
        raise ValueError(f"n-step targets need n >= 1, got {n}")
    t_len, c = r.shape[0] - 1, r.shape[1]
    partial, discount = np.zeros((t_len, c)), np.ones((t_len, c))
    ahead = np.minimum(n, t_len - np.arange(t_len))
    done = np.zeros((t_len, c), dtype=bool)                  # a reward of 1 reached: the rest is clipped
    padded = np.concatenate([r, np.zeros((n, c))])            # past the video's end: no reward
    for j in range(1, n + 1):                                 # frame t + j of every transition t at once
        live = (ahead >= j)[:, None] & ~done                  # (T-1, C)
        rj = padded[j : j + t_len]                            # (T-1, C)
        partial = np.where(live, partial + discount * rj, partial)
        hit = live & (rj >= 1.0)
        partial = np.where(hit, np.minimum(partial, 1.0), partial)
        done |= hit
        discount = np.where(live & ~hit, discount * gamma, np.where(done, 0.0, discount))
    return partial.astype(np.float32), discount.astype(np.float32), ahead.astype(np.int64)


class WithNStep(_PerVideo):
    """Adds the n-step target's parts to the items of a quadruple dataset: `nstep_obs` (the frame
    `ahead` steps after the transition's first frame), `nstep_reward` (5,) and `nstep_discount` (5,) (see
    `nstep_parts`). `frame_of(video, t)` gives frame t as the dataset's `obs` is given."""

    def __init__(self, base: Dataset, locate: Callable[[int], tuple[int, int]],
                 rewards_of: Callable[[int], Any], frame_of: Callable[[int, int], torch.Tensor],
                 n: int, gamma: float) -> None:
        if n < 1:
            raise ValueError(f"model.n_step must be >= 1, got {n}")
        super().__init__(base, locate, rewards_of)
        self.frame_of, self.n, self.gamma = frame_of, int(n), float(gamma)

    def _compute(self, rewards: np.ndarray) -> tuple[torch.Tensor, torch.Tensor, np.ndarray]:
        partial, discount, ahead = nstep_parts(rewards, self.n, self.gamma)
        return torch.from_numpy(partial), torch.from_numpy(discount), ahead

    def _add(self, item: dict[str, torch.Tensor], v: int, t: int, per_video: Any) -> None:
        partial, discount, ahead = per_video
        item["nstep_obs"] = self.frame_of(v, t + int(ahead[t]))
        item["nstep_reward"], item["nstep_discount"] = partial[t], discount[t]


def with_nstep(dataset: Dataset, n: int, gamma: float) -> Dataset:
    """The dataset with n-step targets' parts in its items (`model.n_step` of the dqn learner)."""
    locate, rewards_of = _locate_and_rewards(dataset, "build n-step targets")
    if (frame := getattr(dataset, "frame", None)) is None:   # VideoQuadruples and QuadrupleDataset have it
        raise ValueError(f"cannot build n-step targets for {type(dataset).__name__}: it needs "
                         "frame(video, t)")
    return WithNStep(dataset, locate, rewards_of, frame, n, gamma)


class StoreStrongDataset(Dataset):
    """Frames of a frame store with their ground truth `steps_next` (3, 5) (the strong learner's data).

    Items: `obs` uint8 (3V, H, W) (front view, or all 4 with `views=4`), `steps_next` float32 (3, 5):
    the robot actions to success after each move action (`vlv.sim.optimal`).
    Opens the store lazily, so it works with DataLoader workers.
    """

    def __init__(self, root: Any, views: int = 1) -> None:
        store = FrameStore(root)
        if views not in (1, 4) or views > store.views:
            raise ValueError(f"views={views} is invalid for store {store.root} with {store.views} views")
        self.root, self.views = store.root, int(views)
        self.names = [v.name for v in store.videos]
        self.steps_next = []
        for name in self.names:
            meta = store.meta(name, ["steps_next"])
            if "steps_next" not in meta:
                raise ValueError(f"video {name!r} of {store.root} has no 'steps_next' ground truth "
                                 "(a store written before it: rebuild the V_syn data)")
            self.steps_next.append(np.asarray(meta["steps_next"], np.float32))
        self.index = [(i, t) for i, d in enumerate(self.steps_next) for t in range(len(d))]
        self._store: Any = None

    def __len__(self) -> int:
        return len(self.index)

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_store": None}

    def __getitem__(self, j: int) -> dict[str, torch.Tensor]:
        if self._store is None:
            self._store = FrameStore(self.root)
        i, t = self.index[j]
        f = self._store.frames(self.names[i])[t : t + 1, : self.views]          # (1, V, H, W, 3)
        return {"obs": _chw(f)[0], "steps_next": torch.from_numpy(self.steps_next[i][t])}


class StreamLoader(DataLoader):
    """A DataLoader over a seeded with-replacement sampler; `reseed(step)` gives a resumed run fresh draws."""

    base_seed: int  # set by make_loader

    def reseed(self, step: int) -> None:
        """Continue with a stream that depends on the resume step (instead of replaying the first batches)."""
        cast(RandomSampler, self.sampler).generator.manual_seed(int(self.base_seed) * 1_000_003 + int(step))


def make_loader(
    dataset: Dataset, batch_size: int, steps: int, num_workers: int = 0, seed: int = 0
) -> StreamLoader:
    """A loader drawing `steps * batch_size` items with replacement (a seeded, reproducible stream)."""
    if len(dataset) == 0:  # type: ignore[arg-type]
        raise ValueError("the learner's dataset is empty: no quadruples to train on")
    if batch_size < 1 or steps < 1:
        raise ValueError(f"batch_size and steps must be >= 1, got {batch_size} and {steps}")
    g = torch.Generator().manual_seed(int(seed))
    sampler = RandomSampler(cast(Sized, dataset), replacement=True, num_samples=int(steps) * int(batch_size),
                            generator=g)
    loader = StreamLoader(dataset, batch_size=int(batch_size), sampler=sampler, num_workers=int(num_workers),
                          persistent_workers=num_workers > 0, drop_last=True,
                          multiprocessing_context=loader_context(int(num_workers)))
    loader.base_seed = int(seed)
    return loader
