"""The frame store: one on-disk format for every video source (interaction, V_syn, walkthrough, yt).

Layout of a store rooted at `<root>`::

    <root>/index.json                  the index (the commit point; written atomically)
    <root>/videos/<name>.frames.npy    uint8 (T, V, H, W, 3), one file per video (np.save)
    <root>/videos/<name>.meta.npz      per-frame ground truth where the source has it (np.savez)

or, in a store created with `codec="jpeg"` (`vlv.data.store.jpegshard`), instead of the .frames.npy::

    <root>/shards/<name>.tar           one JPEG per frame and view, WebDataset layout
    <root>/shards/<name>.tar.idx.npy   int64 (T, V, 2) byte offset and size of each JPEG in the tar

`index.json` holds::

    {"format": 1, "source": "syn", "image_size": 64, "views": 4, "info": {...store-wide...},
     "videos": [{"name": ..., "length": T, "views": V, "shard": "videos/<name>.frames.npy",
                 "meta": "videos/<name>.meta.npz", "content_hash": ..., "frames_sha256": ...,
                 "info": {...per-source...}}, ...]}

A jpeg store's index also has `"codec": "jpeg", "quality": Q` (a raw store's index has no codec
key, so raw stores are byte-for-byte what they were). Names are validated when the index is read:
each video's files must be exactly the paths its name gives, so a tampered index cannot point a
read or a write outside the store.

`content_hash` is the caller's key for the video (a hash of the config that produced it, or the
sha256 of the source file for ingested videos); `frames_sha256` is the sha256 of the frames array
bytes (for a jpeg video: of the shard file), used to verify a video on resume.

Meta keys (present when the source has the ground truth):
`action` (T-1,) int8 true action between t and t+1 (-1 unknown); `collided` (T-1,) bool;
`random_action` (T-1,) bool (V_syn: the action was the injected random one);
`pose` (T, 3) float32 (x, y, yaw);
`visible` (T, 5) bool (class visible in the front view's segmentation); `dist` (T, 5) float32
geodesic metres to the nearest instance; `dist_next` (T, 3, 5) float32 the same after each move
action; `depth` (T, H, W) float16 (interaction data only). For 4-view tours the views are front,
left, back, right relative to the direction of motion (view 0 = front).

Writes are atomic: a video's files are written to temporary names, fsynced and renamed into place,
and only then is the video entered in the index (itself written to a temporary file and renamed).
A crash mid-write therefore never leaves a video that the index lists; `has(..., verify=True)`
re-hashes the frames on resume.
"""

from __future__ import annotations

import json
import os
from collections import OrderedDict
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from vlv.data.store.jpegshard import DEFAULT_QUALITY, IDX_SUFFIX, FdCache, JpegFrames, load_offsets
from vlv.data.store.layout import (
    CODECS,
    FORMAT_VERSION,
    INDEX_NAME,
    SHARD_DIR,
    TRANSITION_KEYS,
    VIDEO_DIR,
    VideoInfo,
    video_paths,
)
from vlv.data.store.writer import VideoFileWriter, write_video_files
from vlv.fileio import array_sha256, atomic_write, config_hash, file_sha256, fsync_dir

__all__ = [
    "CODECS",
    "FORMAT_VERSION",
    "FrameStore",
    "TRANSITION_KEYS",
    "VideoFileWriter",
    "VideoInfo",
    "config_hash",
    "file_sha256",
    "write_video_files",
]


class FrameStore:
    """A directory of videos in the format above. `FrameStore(root)` opens an existing store."""

    def __init__(self, root: str | os.PathLike[str]):
        self.root = Path(root)
        index = self.root / INDEX_NAME
        if not index.is_file():
            raise FileNotFoundError(f"no frame store at {self.root}: {index} does not exist")
        try:
            data = json.loads(index.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"corrupt frame store index {index}: {e}") from None
        if not isinstance(data, dict):
            raise ValueError(f"corrupt frame store index {index}: not a JSON object")
        for key in ("format", "source", "image_size", "views", "videos"):
            if key not in data:
                raise ValueError(f"corrupt frame store index {index}: missing key {key!r}")
        if data["format"] != FORMAT_VERSION:
            raise ValueError(f"frame store {index} has format {data['format']}, expected {FORMAT_VERSION}")
        self.source: str = str(data["source"])
        self.image_size: int = int(data["image_size"])
        self.views: int = int(data["views"])
        self.info: dict[str, Any] = dict(data.get("info", {}))
        self.codec: str = str(data.get("codec", "npy"))
        if self.codec not in CODECS:
            raise ValueError(f"frame store {index} has codec {self.codec!r}, expected one of {CODECS}")
        self.quality: int = int(data.get("quality", DEFAULT_QUALITY))
        self._videos: dict[str, VideoInfo] = {}
        for d in data["videos"]:
            v = VideoInfo.from_json(d)
            try:
                want = video_paths(v.name, self.codec)
            except ValueError as e:
                raise ValueError(f"corrupt frame store index {index}: {e}") from None
            if (v.shard, v.meta_file) != want:
                raise ValueError(
                    f"corrupt frame store index {index}: video {v.name!r} names files "
                    f"{v.shard!r}, {v.meta_file!r}; expected {want[0]!r}, {want[1]!r}"
                )
            self._videos[v.name] = v
        self._dirty = False
        self._fds = FdCache()
        self._offsets: OrderedDict[str, np.ndarray] = OrderedDict()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_offsets"] = OrderedDict()
        return state

    def set_max_open(self, n: int) -> None:
        """Bound the shard files this store keeps open (least recently used are closed first)."""
        self._fds.close()
        self._fds = FdCache(n)

    # ------------------------------------------------------------------ creation
    @classmethod
    def create(
        cls,
        root: str | os.PathLike[str],
        *,
        source: str,
        image_size: int,
        views: int,
        info: Mapping[str, Any] | None = None,
        codec: str | None = None,
        quality: int | None = None,
    ) -> FrameStore:
        """Create an empty store, or open the existing one at `root` for resuming.

        An existing store must agree on `source`, `image_size`, `views` and `codec` (ValueError
        otherwise). `codec`: "npy" (raw uint8, memory-mapped) or "jpeg" (shards at `quality`); None
        keeps an existing store's codec (so a caller can create the store with a codec first and a
        generator that names none then fills it), and means "npy" for a new one.
        """
        if image_size <= 0 or views <= 0:
            raise ValueError(f"image_size and views must be positive, got {image_size}, {views}")
        if codec is not None and codec not in CODECS:
            raise ValueError(f"unknown store codec {codec!r}; expected one of {CODECS}")
        if quality is not None and not 1 <= int(quality) <= 100:
            raise ValueError(f"JPEG quality must be in [1, 100], got {quality}")
        root = Path(root)
        if (root / INDEX_NAME).is_file():
            store = cls(root)
            codec = store.codec if codec is None else codec
            for key, want, have in (
                ("source", source, store.source),
                ("image_size", image_size, store.image_size),
                ("views", views, store.views),
                ("codec", codec, store.codec),
            ):
                if want != have:
                    raise ValueError(f"frame store {root} has {key}={have!r}, requested {want!r}")
            if info:
                store.info.update(info)
                store._dirty = True
                store.commit()
            return store
        (root / VIDEO_DIR).mkdir(parents=True, exist_ok=True)
        index = {
            "format": FORMAT_VERSION,
            "source": source,
            "image_size": int(image_size),
            "views": int(views),
            "info": dict(info or {}),
            **({"codec": codec, "quality": int(quality or DEFAULT_QUALITY)} if codec not in (None, "npy")
               else {}),
            "videos": [],
        }
        atomic_write(root / INDEX_NAME, lambda f: f.write(json.dumps(index, indent=1).encode()))
        fsync_dir(root)
        return cls(root)

    # ------------------------------------------------------------------ reading
    @property
    def videos(self) -> list[VideoInfo]:
        """Index entries of the committed videos, in insertion order."""
        return list(self._videos.values())

    def __len__(self) -> int:
        return len(self._videos)

    def __contains__(self, name: object) -> bool:
        return name in self._videos

    def video(self, name: str) -> VideoInfo:
        try:
            return self._videos[name]
        except KeyError:
            raise KeyError(f"video {name!r} is not in the frame store {self.root}") from None

    def frames(self, name: str) -> np.ndarray | JpegFrames:
        """uint8 (T, V, H, W, 3): memory-mapped read-only (npy), or an array-like that decodes the
        frames it is indexed with (jpeg)."""
        v = self.video(name)
        path = self.root / v.shard
        if self.codec == "jpeg":
            offsets = self._offsets.get(name)
            if offsets is None:
                idx = path.with_name(path.name + IDX_SUFFIX)
                if not (path.is_file() and idx.is_file()):
                    raise FileNotFoundError(f"frames of video {name!r} missing: {path}")
                offsets = self._offsets[name] = load_offsets(idx)
                while len(self._offsets) > 4096:  # tables are small; bound them for huge stores
                    self._offsets.popitem(last=False)
            return JpegFrames(str(path), offsets, self.image_size, self._fds)
        if not path.is_file():
            raise FileNotFoundError(f"frames of video {name!r} missing: {path}")
        return np.load(path, mmap_mode="r")

    def meta(self, name: str, keys: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """Per-frame ground truth of a video (empty dict when the source has none); `keys` selects
        which arrays to load (those present)."""
        v = self.video(name)
        path = self.root / v.meta_file
        if not path.is_file():
            raise FileNotFoundError(f"meta of video {name!r} missing: {path}")
        with np.load(path) as z:
            return {k: z[k] for k in z.files if keys is None or k in keys}

    @property
    def total_frames(self) -> int:
        return sum(v.length for v in self._videos.values())

    def has(self, name: str, content_hash: str | None = None, *, verify: bool = False) -> bool:
        """True if `name` is committed, its files exist, its content hash equals `content_hash`
        (when given) and, with `verify`, its frames file still hashes to the recorded sha256."""
        v = self._videos.get(name)
        if v is None:
            return False
        if content_hash is not None and v.hash != content_hash:
            return False
        fpath, mpath = self.root / v.shard, self.root / v.meta_file
        if not (fpath.is_file() and mpath.is_file()):
            return False
        if self.codec == "jpeg":
            try:
                offsets = load_offsets(fpath.with_name(fpath.name + IDX_SUFFIX))
            except (ValueError, OSError, EOFError):
                return False
            end = int((offsets[..., 0] + offsets[..., 1]).max()) if offsets.size else 0
            if offsets.shape[:2] != (v.length, v.views) or fpath.stat().st_size < end:
                return False
            return not verify or file_sha256(fpath) == v.frames_sha256
        try:
            arr = np.load(fpath, mmap_mode="r")
        except (ValueError, OSError, EOFError):
            return False
        if arr.shape[:2] != (v.length, v.views):
            return False
        return not verify or array_sha256(np.asarray(arr)) == v.frames_sha256

    # ------------------------------------------------------------------ writing
    def write_video(
        self,
        name: str,
        frames: np.ndarray,
        meta: Mapping[str, np.ndarray] | None = None,
        info: Mapping[str, Any] | None = None,
        *,
        content_hash: str | None = None,
        commit: bool = True,
    ) -> VideoInfo:
        """Write one video atomically and enter it in the index.

        `frames` uint8 (T, V, H, W, 3) with V = store.views and H = W = store.image_size; `meta`
        arrays whose first axis is T (or T-1 for the TRANSITION_KEYS). `content_hash` defaults to the
        frames' sha256. With `commit=False` the index is written at the next `commit()` (for batches; a
        crash before it only loses the uncommitted entries, whose files are rewritten on resume).
        """
        if name in self._videos:  # overwriting: un-list it first so a crash cannot mix old and new
            del self._videos[name]
            self._dirty = True
            self.commit()
        v = write_video_files(
            self.root,
            name,
            frames,
            meta,
            info,
            views=self.views,
            image_size=self.image_size,
            content_hash=content_hash,
            codec=self.codec,
            quality=self.quality,
        )
        self._offsets.pop(name, None)
        self.add(v, commit=commit)
        return v

    def add(self, video: VideoInfo, *, commit: bool = True) -> None:
        """Enter a video whose files `write_video_files` has written (e.g. in a worker process)."""
        if video.views != self.views:
            raise ValueError(f"video {video.name!r} has {video.views} views, store has {self.views}")
        if not (self.root / video.shard).is_file():
            raise FileNotFoundError(f"frames of video {video.name!r} missing: {self.root / video.shard}")
        if (video.shard, video.meta_file) != video_paths(video.name, self.codec):
            raise ValueError(f"video {video.name!r} was written for another codec than this store's")
        self._videos.pop(video.name, None)
        self._offsets.pop(video.name, None)
        self._videos[video.name] = video
        self._dirty = True
        if commit:
            self.commit()

    def remove(self, name: str, *, commit: bool = True) -> VideoInfo:
        """Un-list a video (its files stay until the caller deletes them); returns its entry."""
        v = self.video(name)
        del self._videos[name]
        self._offsets.pop(name, None)
        self._dirty = True
        if commit:
            self.commit()
        return v

    def remove_partial_files(self) -> list[str]:
        """Delete the temporary files of writes that never finished (a killed writer leaves them).
        Only safe while no other process writes to this store."""
        gone = []
        for sub in (VIDEO_DIR, SHARD_DIR, "."):
            d = self.root / sub
            if d.is_dir():
                for p in d.iterdir():
                    ours = sub != "." or p.name.startswith(".index.json.")
                    if p.name.startswith(".") and p.name.endswith((".building", ".tmp")) and ours:
                        p.unlink(missing_ok=True)
                        gone.append(p.name)
        return gone

    def sort_videos(self) -> None:
        """Order the index by video name (generators call it so that the order is deterministic)."""
        order = sorted(self._videos)
        if order != list(self._videos):
            self._videos = {n: self._videos[n] for n in order}
            self._dirty = True
            self.commit()

    def commit(self) -> None:
        """Write the index atomically (no-op when nothing changed)."""
        if not self._dirty:
            return
        index = {
            "format": FORMAT_VERSION,
            "source": self.source,
            "image_size": self.image_size,
            "views": self.views,
            "info": self.info,
            **({"codec": self.codec, "quality": self.quality} if self.codec != "npy" else {}),
            "videos": [v.to_json() for v in self._videos.values()],
        }
        atomic_write(self.root / INDEX_NAME, lambda f: f.write(json.dumps(index, indent=1).encode()))
        fsync_dir(self.root)
        self._dirty = False

    def set_info(self, **info: Any) -> None:
        """Update store-wide info (e.g. an ingestion manifest) and commit it."""
        self.info.update(info)
        self._dirty = True
        self.commit()

    def __repr__(self) -> str:
        return (
            f"FrameStore({str(self.root)!r}, source={self.source!r}, videos={len(self)}, "
            f"frames={self.total_frames}, views={self.views}, image_size={self.image_size})"
        )
