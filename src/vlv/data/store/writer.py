"""Writing one video into a frame store's files: `VideoFileWriter` streams frames to a hidden temporary
file and renames everything into place on `finish`; `write_video_files` writes a whole array at once.
Neither lists the video: `FrameStore.add` does (`vlv.data.store`)."""

from __future__ import annotations

import hashlib
import io
import json
import os
import struct
import tarfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from vlv.data.store.jpegshard import DEFAULT_QUALITY, IDX_SUFFIX, encode_rgb
from vlv.data.store.layout import (
    CODECS,
    INDEX_NAME,
    TRANSITION_KEYS,
    VIDEO_DIR,
    VideoInfo,
    check_name,
    video_paths,
)
from vlv.fileio import file_sha256, fsync_dir


def write_video_files(
    root: str | os.PathLike[str],
    name: str,
    frames: np.ndarray,
    meta: Mapping[str, np.ndarray] | None,
    info: Mapping[str, Any] | None,
    *,
    views: int,
    image_size: int,
    content_hash: str | None = None,
    codec: str | None = None,
    quality: int | None = None,
) -> VideoInfo:
    """Validate and atomically write one video's frames and meta files under `root`; returns the
    index entry (not yet listed: pass it to `FrameStore.add`). Safe to call from worker processes.
    `codec`/`quality` None: those of the store at `root` (npy when there is none yet)."""
    frames = np.asarray(frames)
    s = image_size
    if frames.dtype != np.uint8:
        raise ValueError(f"video {name!r}: frames must be uint8, got {frames.dtype}")
    if frames.ndim != 5 or frames.shape[1:] != (views, s, s, 3):
        raise ValueError(f"video {name!r}: frames shape {frames.shape}, expected (T, {views}, {s}, {s}, 3)")
    if codec is None:
        codec, q = store_codec(root)
        quality = q if quality is None else quality
    w = VideoFileWriter(root, name, views=views, image_size=image_size, codec=codec,
                        quality=DEFAULT_QUALITY if quality is None else quality)
    try:
        for f in frames:
            w.append(f)
        return w.finish(meta, info, content_hash=content_hash)
    finally:
        w.abort()


_CODECS: dict[tuple[str, int], tuple[str, int]] = {}
NPY_HEADER_BYTES = 128  # an .npy v1.0 header for a 5-d uint8 array, padded as numpy pads it


def npy_header(shape: tuple[int, ...]) -> bytes:
    """The .npy v1.0 header of a C-order uint8 array of `shape`, exactly NPY_HEADER_BYTES long."""
    body = f"{{'descr': '|u1', 'fortran_order': False, 'shape': {tuple(int(n) for n in shape)!r}, }}".encode()
    pad = NPY_HEADER_BYTES - 10 - len(body) - 1
    if pad < 0:
        raise ValueError(f"shape {shape} does not fit an .npy header of {NPY_HEADER_BYTES} bytes")
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", NPY_HEADER_BYTES - 10) + body + b" " * pad + b"\n"


def _replace_into(path: Path, write: Any) -> None:
    """Write via `write(fileobj)` to `.<name>.building` beside `path`, fsync, rename over `path`."""
    tmp = path.with_name(f".{path.name}.building")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def store_codec(root: str | os.PathLike[str]) -> tuple[str, int]:
    """(codec, quality) of the store at `root`, read once per process (a store never changes codec)."""
    index = Path(root) / INDEX_NAME
    if not index.is_file():
        return "npy", DEFAULT_QUALITY
    key = (os.path.abspath(root), os.stat(root).st_ino)  # a store made anew at the same path is another
    if key not in _CODECS:
        data = json.loads(index.read_text())
        _CODECS[key] = (str(data.get("codec", "npy")), int(data.get("quality", DEFAULT_QUALITY)))
    return _CODECS[key]


class VideoFileWriter:
    """Streams one video's frames to disk (so a long video is never held whole in memory), then
    `finish` writes its meta and renames everything into place, frames file last.

    Frames go to a hidden temporary file beside the final one (`.<name>...building`), which a
    crash leaves behind unlisted and the next write of that video replaces."""

    def __init__(self, root: str | os.PathLike[str], name: str, *, views: int, image_size: int,
                 codec: str = "npy", quality: int = DEFAULT_QUALITY):
        check_name(name)
        if codec not in CODECS:
            raise ValueError(f"unknown store codec {codec!r}; expected one of {CODECS}")
        self.root, self.name, self.views, self.size = Path(root), name, views, image_size
        self.codec, self.quality = codec, int(quality)
        self.shard, self.meta_file = video_paths(name, codec)
        self.final = self.root / self.shard
        self.final.parent.mkdir(parents=True, exist_ok=True)
        (self.root / VIDEO_DIR).mkdir(parents=True, exist_ok=True)
        self.tmp = self.final.with_name(f".{self.final.name}.building")
        self._f = open(self.tmp, "wb")  # noqa: SIM115 - closed in finish or abort
        if codec == "npy":  # room for the header, written in place once the length is known
            self._f.write(b"\0" * NPY_HEADER_BYTES)
        self._sha = hashlib.sha256()
        self._offsets: list[np.ndarray] = []
        self._tar = None
        if codec == "jpeg":
            self._tar = tarfile.open(fileobj=self._f, mode="w", format=tarfile.PAX_FORMAT)  # noqa: SIM115
        self.length = 0

    def append(self, frame: np.ndarray) -> None:
        """One time step: uint8 (V, H, W, 3)."""
        a = np.ascontiguousarray(frame)
        if a.dtype != np.uint8 or a.shape != (self.views, self.size, self.size, 3):
            raise ValueError(f"video {self.name!r}: frame {a.shape} {a.dtype}, expected "
                             f"({self.views}, {self.size}, {self.size}, 3) uint8")
        if self._tar is not None:
            row = np.zeros((self.views, 2), np.int64)
            for k in range(self.views):
                data = encode_rgb(a[k], self.quality)
                ti = tarfile.TarInfo(f"{self.name}/{self.length:06d}.v{k}.jpg")
                ti.size, ti.mtime, ti.mode = len(data), 0, 0o644
                self._tar.addfile(ti, io.BytesIO(data))
                # addfile works on a copy of `ti`; the data ends the member, padded to 512-byte blocks
                padded = -(-len(data) // tarfile.BLOCKSIZE) * tarfile.BLOCKSIZE
                row[k] = (self._tar.offset - padded, len(data))
            self._offsets.append(row)
        else:
            self._f.write(a.data)
            self._sha.update(a.data)
        self.length += 1

    def finish(self, meta: Mapping[str, np.ndarray] | None, info: Mapping[str, Any] | None, *,
               content_hash: str | None = None) -> VideoInfo:
        t = self.length
        if t < 1:
            raise ValueError(f"video {self.name!r}: no frames")
        checked: dict[str, np.ndarray] = {}
        for k, a in dict(meta or {}).items():
            a = np.asarray(a)
            want = t - 1 if k in TRANSITION_KEYS else t
            if a.ndim == 0 or a.shape[0] != want:
                raise ValueError(
                    f"video {self.name!r}: meta[{k!r}] has shape {a.shape}, first axis must be {want}"
                )
            checked[k] = a
        # temporary names are fixed per video, so a rerun of a killed write replaces its leftovers
        # numpy's stub checks **arrays against savez's allow_pickle: bool keyword
        _replace_into(self.root / self.meta_file, lambda f: np.savez(f, **checked))  # type: ignore[arg-type]
        if self._tar is not None:
            self._tar.close()
            offsets = np.stack(self._offsets)
            _replace_into(self.root / (self.shard + IDX_SUFFIX), lambda f: np.save(f, offsets))
        else:
            self._f.seek(0)
            self._f.write(npy_header((t, self.views, self.size, self.size, 3)))
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()
        sha = file_sha256(self.tmp) if self._tar is not None else self._sha.hexdigest()
        os.replace(self.tmp, self.final)
        fsync_dir(self.final.parent)
        fsync_dir(self.root / VIDEO_DIR)
        return VideoInfo(
            name=self.name,
            length=t,
            views=self.views,
            hash=content_hash or sha,
            shard=self.shard,
            meta_file=self.meta_file,
            frames_sha256=sha,
            info=dict(info or {}),
        )

    def abort(self) -> None:
        """Drop the temporary file (no-op after finish)."""
        if not self._f.closed:
            self._f.close()
        self.tmp.unlink(missing_ok=True)
