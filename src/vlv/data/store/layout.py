"""The frame store's on-disk names: format constants, the paths a video name gives, and a video's index
entry (`VideoInfo`). The layout itself is described in `vlv.data.store`."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

FORMAT_VERSION = 1
INDEX_NAME = "index.json"
VIDEO_DIR = "videos"
SHARD_DIR = "shards"
CODECS = ("npy", "jpeg")
TRANSITION_KEYS = frozenset(
    {"action", "collided", "random_action"}
)  # meta arrays with one entry per transition (T-1)
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,199}$")


def check_name(name: object) -> str:
    if not isinstance(name, str) or not _NAME_RE.match(name) or ".." in name:
        raise ValueError(f"invalid video name {name!r}: use letters, digits, '_', '-', '.'")
    return name


def video_paths(name: str, codec: str) -> tuple[str, str]:
    """(frames file, meta file) of a video, relative to the store root."""
    check_name(name)
    frames = f"{SHARD_DIR}/{name}.tar" if codec == "jpeg" else f"{VIDEO_DIR}/{name}.frames.npy"
    return frames, f"{VIDEO_DIR}/{name}.meta.npz"


@dataclass(frozen=True)
class VideoInfo:
    """One video's index entry."""

    name: str
    length: int
    views: int
    hash: str
    shard: str
    meta_file: str
    frames_sha256: str
    info: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "length": self.length,
            "views": self.views,
            "shard": self.shard,
            "meta": self.meta_file,
            "content_hash": self.hash,
            "frames_sha256": self.frames_sha256,
            "info": self.info,
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> VideoInfo:
        try:
            return cls(
                name=str(d["name"]),
                length=int(d["length"]),
                views=int(d["views"]),
                hash=str(d["content_hash"]),
                shard=str(d["shard"]),
                meta_file=str(d["meta"]),
                frames_sha256=str(d["frames_sha256"]),
                info=dict(d.get("info", {})),
            )
        except KeyError as e:
            raise ValueError(f"index entry {d.get('name', '?')!r} lacks key {e.args[0]!r}") from None
