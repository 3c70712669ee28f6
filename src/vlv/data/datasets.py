"""torch Datasets over a frame store: consecutive pairs, whole trajectories, labelled quadruples.

All three hold only the store path and small index arrays, and open the memory maps (or, for a
jpeg store, the shard files) lazily in the process that reads them, so they work with
`DataLoader(num_workers=N)`. At most `max_open` videos are open at a time per process (least
recently used closed first; default `VLV_MAX_OPEN_VIDEOS` or 128), so a store may hold more
videos than the process may open files. Images come out as
`uint8` tensors `(C, H, W)`; networks convert them to float on the device.

- `PairDataset(store, view=0)`: `obs`, `next_obs` (3, H, W), `action` int64 (true action, -1 if the
  source has none), `index`.
- `TrajectoryDataset(store, view=0)`: one item per video: `frames` (T, 3, H, W) (or (T, V, 3, H, W)
  with `view=None`), `action` (T-1,) int64, `length`, `name`, and the float ground truth that
  the source has (`pose`, `visible`, `dist`). Variable length: use batch_size=1 or `collate=list`.
- `QuadrupleDataset(store, labels_dir, views="front"|"pano")`: `obs`, `next_obs` (C, H, W) with
  C = 3 or 12 (front, left, back, right stacked), `action` int64 and `action_conf` float32 from the
  labels, `reward` float32 (5,) of the next frame, `index`. Labels are `<labels_dir>/<name>.npz`
  with `action` (T-1,) int64, `action_conf` (T-1,) float32, `reward` (T, 5) float32.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
from torch.utils.data import Dataset

from vlv.data.store import FrameStore
from vlv.sim.classes import NUM_CLASSES


class _StoreReader:
    """Per-process lazy access to a store's memory maps (safe to pickle into DataLoader workers)."""

    def __init__(self, store: FrameStore | str | os.PathLike[str], in_memory: bool = False,
                 max_open: int | None = None):
        st = store if isinstance(store, FrameStore) else FrameStore(store)
        self.max_open = max(1, int(max_open or cast(str | int, os.environ.get("VLV_MAX_OPEN_VIDEOS", 128))))
        st.set_max_open(self.max_open)
        self.root = st.root
        self.names = [v.name for v in st.videos]
        self.lengths = np.array([v.length for v in st.videos], dtype=np.int64)
        self.views = st.views
        self.image_size = st.image_size
        self._store: FrameStore | None = st
        self._maps: OrderedDict[int, Any] = OrderedDict()
        self._pid = os.getpid()
        self.in_memory = in_memory
        if in_memory:
            self._maps = OrderedDict((i, np.array(st.frames(n))) for i, n in enumerate(self.names))

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_store"] = None
        if not self.in_memory:
            state["_maps"] = OrderedDict()
        return state

    @property
    def store(self) -> FrameStore:
        if self._store is None:
            self._store = FrameStore(self.root)
            self._store.set_max_open(self.max_open)
        return self._store

    def frames(self, i: int) -> Any:
        """Video i's frames (T, V, H, W, 3): a memory map, a lazy JPEG view, or an array in memory."""
        if not self.in_memory and self._pid != os.getpid():
            self._maps, self._pid = OrderedDict(), os.getpid()
        a = self._maps.get(i)
        if a is None:
            if not self.in_memory:
                while len(self._maps) >= self.max_open:  # dropping the last reference closes the map
                    self._maps.popitem(last=False)
            a = self._maps[i] = self.store.frames(self.names[i])
        elif not self.in_memory:
            self._maps.move_to_end(i)
        return a

    @property
    def open_videos(self) -> int:
        return len(self._maps)

    def meta(self, i: int, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        return self.store.meta(self.names[i], keys)


def _chw(img: np.ndarray) -> torch.Tensor:
    """(H, W, 3) or (V, H, W, 3) uint8 -> (3V, H, W) uint8 tensor, views stacked along channels."""
    a = np.asarray(img)
    if a.ndim == 3:
        a = a[None]
    v, h, w, c = a.shape
    return torch.from_numpy(np.ascontiguousarray(a.transpose(0, 3, 1, 2).reshape(v * c, h, w)))


class _PairIndex:
    """Maps a flat index over all (video, t) pairs with t < T - 1."""

    def __init__(self, lengths: np.ndarray):
        pairs = np.maximum(lengths - 1, 0)
        self.offsets = np.concatenate([[0], np.cumsum(pairs)])
        self.total = int(self.offsets[-1])

    def locate(self, index: int) -> tuple[int, int]:
        if index < 0:
            index += self.total
        if not 0 <= index < self.total:
            raise IndexError(f"pair index {index} out of range [0, {self.total})")
        v = int(np.searchsorted(self.offsets, index, side="right") - 1)
        return v, int(index - self.offsets[v])


class PairDataset(Dataset):
    """Consecutive frame pairs (t, t+1) of one view with the true action where the source has it."""

    def __init__(self, store: FrameStore | str | os.PathLike[str], view: int = 0, in_memory: bool = False):
        self.reader = _StoreReader(store, in_memory)
        if not 0 <= view < self.reader.views:
            raise ValueError(f"view {view} out of range for a store with {self.reader.views} view(s)")
        self.view = view
        self.index = _PairIndex(self.reader.lengths)
        self.actions = []
        for i, t in enumerate(self.reader.lengths):
            a = self.reader.meta(i, ("action",)).get("action")
            self.actions.append(
                np.full(max(int(t) - 1, 0), -1, np.int64) if a is None else a.astype(np.int64)
            )

    def __len__(self) -> int:
        return self.index.total

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        v, t = self.index.locate(index)
        f = self.reader.frames(v)
        return {
            "obs": _chw(f[t, self.view]),
            "next_obs": _chw(f[t + 1, self.view]),
            "action": torch.tensor(int(self.actions[v][t]), dtype=torch.int64),
            "index": torch.tensor(index, dtype=torch.int64),
        }


class TrajectoryDataset(Dataset):
    """One item per video: all its frames and the per-frame ground truth the source has."""

    GT_KEYS = ("pose", "visible", "dist")

    def __init__(self, store: FrameStore | str | os.PathLike[str], view: int | None = 0):
        self.reader = _StoreReader(store)
        if view is not None and not 0 <= view < self.reader.views:
            raise ValueError(f"view {view} out of range for a store with {self.reader.views} view(s)")
        self.view = view

    def __len__(self) -> int:
        return len(self.reader.names)

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not 0 <= index < len(self):
            raise IndexError(f"video index {index} out of range [0, {len(self)})")
        f = np.asarray(self.reader.frames(index))
        f = f[:, self.view] if self.view is not None else f
        frames = torch.from_numpy(np.ascontiguousarray(np.moveaxis(f, -1, -3)))
        meta = self.reader.meta(index, ("action", *self.GT_KEYS))
        t = int(self.reader.lengths[index])
        a = meta.get("action")
        out: dict[str, Any] = {
            "frames": frames,
            "length": t,
            "name": self.reader.names[index],
            "action": torch.from_numpy(np.full(t - 1, -1, np.int64) if a is None else a.astype(np.int64)),
        }
        for k in self.GT_KEYS:
            if k in meta:
                out[k] = torch.from_numpy(np.asarray(meta[k]))
        return out


class QuadrupleDataset(Dataset):
    """(I_t, a_hat_t, I_t+1, r_t+1) quadruples from pseudo-labels written by the labels stage."""

    def __init__(
        self,
        store: FrameStore | str | os.PathLike[str],
        labels_dir: str | os.PathLike[str],
        views: str = "front",
    ):
        if views not in ("front", "pano"):
            raise ValueError(f"views must be 'front' or 'pano', got {views!r}")
        self.reader = _StoreReader(store)
        if views == "pano" and self.reader.views != 4:
            raise ValueError(f"views='pano' needs a 4-view store, {self.reader.root} has {self.reader.views}")
        self.views = views
        labels_dir = Path(labels_dir)
        if not labels_dir.is_dir():
            raise FileNotFoundError(f"labels_dir {labels_dir} does not exist")
        self.action, self.action_conf, self.reward = [], [], []
        for name, t in zip(self.reader.names, self.reader.lengths, strict=True):
            path = labels_dir / f"{name}.npz"
            if not path.is_file():
                raise FileNotFoundError(f"labels for video {name!r} missing: {path}")
            with np.load(path) as z:
                for key in ("action", "action_conf", "reward"):
                    if key not in z.files:
                        raise ValueError(f"labels file {path} lacks array {key!r}")
                a, c, r = z["action"], z["action_conf"], z["reward"]
            if a.shape != (t - 1,) or c.shape != (t - 1,) or r.shape != (t, NUM_CLASSES):
                raise ValueError(
                    f"labels file {path}: shapes action {a.shape}, action_conf {c.shape}, "
                    f"reward {r.shape}; expected ({t - 1},), ({t - 1},), ({t}, {NUM_CLASSES})"
                )
            self.action.append(a.astype(np.int64))
            self.action_conf.append(c.astype(np.float32))
            self.reward.append(r.astype(np.float32))
        self.index = _PairIndex(self.reader.lengths)

    def __len__(self) -> int:
        return self.index.total

    def _img(self, f: np.ndarray, t: int) -> torch.Tensor:
        return _chw(f[t, 0] if self.views == "front" else f[t])

    def frame(self, v: int, t: int) -> torch.Tensor:
        """Frame t of video v as items give `obs` (for n-step targets, `vlv.learn.datamodule.with_nstep`)."""
        return self._img(self.reader.frames(v), t)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        v, t = self.index.locate(index)
        f = self.reader.frames(v)
        return {
            "obs": self._img(f, t),
            "next_obs": self._img(f, t + 1),
            "action": torch.tensor(int(self.action[v][t]), dtype=torch.int64),
            "action_conf": torch.tensor(float(self.action_conf[v][t]), dtype=torch.float32),
            "reward": torch.from_numpy(self.reward[v][t + 1].copy()),
            "index": torch.tensor(index, dtype=torch.int64),
        }
