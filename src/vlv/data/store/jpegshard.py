"""JPEG frame shards: one tar per video (WebDataset layout) plus an offsets table for random access.

A shard `<name>.tar` holds one member per frame and view, `<name>/<t:06d>.v<k>.jpg`, so
`webdataset.WebDataset("<store>/shards/{...}.tar")` (or plain `tar`) streams it as samples keyed by
`<name>/<t>` with fields `v0.jpg` ... `v<V-1>.jpg`. Beside it, `<name>.tar.idx.npy` is int64
(T, V, 2): each member's byte offset in the tar and its size, so a reader gets frame (t, v) with one
`pread` and one JPEG decode, without scanning the tar.

Why this layout: tar is a format every tool reads, one shard per video keeps every write atomic
(temporary name, fsync, rename) and lets worker processes write their own shards with no shared
state, and the index stays the only commit point. JPEG at quality 90 keeps a 224-px frame at a few
KB (rendered) to about 20 KB (textured real video) where the raw frame is 147 KB.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np
import simplejpeg

DEFAULT_QUALITY = 90
IDX_SUFFIX = ".idx.npy"


def encode_rgb(rgb: np.ndarray, quality: int = DEFAULT_QUALITY) -> bytes:
    """JPEG bytes of an RGB uint8 (H, W, 3) frame (4:2:0 chroma, as video codecs keep it)."""
    return simplejpeg.encode_jpeg(np.ascontiguousarray(rgb), quality=int(quality), colorspace="RGB",
                                  colorsubsampling="420")


def decode_rgb(data: bytes) -> np.ndarray:
    """RGB uint8 (H, W, 3) of JPEG bytes. simplejpeg (libjpeg-turbo) decodes a 224-px frame in about
    half the time OpenCV takes, to the same pixels; the loader's rate is mostly this call."""
    try:
        return simplejpeg.decode_jpeg(data, colorspace="RGB")
    except ValueError as e:
        raise ValueError(f"corrupt JPEG frame in shard: {e}") from None


class FdCache:
    """Open read-only file descriptors in a bounded LRU (a store can hold more videos than a process
    may open files). Reopened after a fork, since descriptors must not be shared across processes."""

    def __init__(self, max_open: int = 64):
        self.max_open = max(1, int(max_open))
        self._fds: OrderedDict[str, int] = OrderedDict()
        self._pid = os.getpid()

    def get(self, path: str) -> int:
        if self._pid != os.getpid():
            self._fds, self._pid = OrderedDict(), os.getpid()  # the parent's fds stay the parent's
        fd = self._fds.get(path)
        if fd is not None:
            self._fds.move_to_end(path)
            return fd
        while len(self._fds) >= self.max_open:
            _, old = self._fds.popitem(last=False)
            os.close(old)
        fd = self._fds[path] = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
        return fd

    def close(self) -> None:
        if self._pid == os.getpid():
            for fd in self._fds.values():
                os.close(fd)
        self._fds.clear()

    def __len__(self) -> int:
        return len(self._fds)

    def __getstate__(self) -> dict[str, Any]:
        return {"max_open": self.max_open}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["max_open"])  # type: ignore[misc]


def _select(index: Any, n: int) -> tuple[np.ndarray, bool]:
    """Positions selected by a numpy-style index on an axis of length n, and whether it was a scalar."""
    if isinstance(index, (int, np.integer)):
        i = int(index)
        if not -n <= i < n:
            raise IndexError(f"index {i} out of range for axis of length {n}")
        return np.array([i % n]), True
    return np.arange(n)[index], False


class JpegFrames:
    """Array-like (T, V, H, W, 3) uint8 view of one shard, decoding only the frames that are indexed.

    `f[t]`, `f[t, v]` decode at once; `f[:, 0]`, `f[a:b]` give a lazy view; `np.asarray(f)` decodes
    the whole view. `read(t, v)` is the fast path for one frame."""

    def __init__(self, path: str, offsets: np.ndarray, image_size: int, fds: FdCache,
                 t_sel: np.ndarray | None = None, v_sel: np.ndarray | None = None, v_scalar: bool = False):
        self.path, self.offsets, self.image_size, self.fds = path, offsets, image_size, fds
        self._t = np.arange(offsets.shape[0]) if t_sel is None else t_sel
        self._v = np.arange(offsets.shape[1]) if v_sel is None else v_sel
        self._v_scalar = v_scalar

    @property
    def shape(self) -> tuple[int, ...]:
        s = self.image_size
        return (len(self._t), *(() if self._v_scalar else (len(self._v),)), s, s, 3)

    @property
    def ndim(self) -> int:
        return len(self.shape)

    dtype = np.dtype(np.uint8)

    def __len__(self) -> int:
        return len(self._t)

    def read(self, t: int, v: int) -> np.ndarray:
        off, size = self.offsets[t, v]
        data = os.pread(self.fds.get(self.path), int(size), int(off))
        if len(data) != size:
            raise OSError(f"shard {self.path} is truncated (frame {t}, view {v})")
        return decode_rgb(data)

    def _decode(self, ts: np.ndarray, vs: np.ndarray, v_scalar: bool) -> np.ndarray:
        s = self.image_size
        out = np.empty((len(ts), len(vs), s, s, 3), np.uint8)
        for i, t in enumerate(ts):
            for j, v in enumerate(vs):
                out[i, j] = self.read(int(t), int(v))
        return out[:, 0] if v_scalar else out

    def __getitem__(self, key: Any) -> Any:
        key = key if isinstance(key, tuple) else (key,)
        if any(k is Ellipsis or k is None for k in key):
            return np.asarray(self)[key]
        t_pos, t_scalar = _select(key[0], len(self._t))
        ts = self._t[t_pos]
        rest = key[1:]
        vs, v_scalar = self._v, self._v_scalar
        if not self._v_scalar and rest:
            v_pos, v_scalar = _select(rest[0], len(self._v))
            vs, rest = self._v[v_pos], rest[1:]
        if t_scalar:
            a = self._decode(ts, vs, v_scalar)[0]
            return a[rest] if rest else a
        view = JpegFrames(self.path, self.offsets, self.image_size, self.fds, ts, vs, v_scalar)
        return np.asarray(view)[(slice(None), *rest)] if rest else view

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        a = self._decode(self._t, self._v, self._v_scalar)
        return a if dtype is None else a.astype(dtype)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]


def load_offsets(path: Path) -> np.ndarray:
    a = np.load(path)
    if a.dtype != np.int64 or a.ndim != 3 or a.shape[2] != 2:
        raise ValueError(f"corrupt shard offsets table {path}: {a.dtype} {a.shape}")
    return a

