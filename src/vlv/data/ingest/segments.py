"""One unit of ingestion work: a file's kept frames streamed into store videos, one per run of
consecutive samples (`vlv.data.ingest`'s "Segments"), and the manifest record of the file."""

from __future__ import annotations

import os
import re
import stat
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vlv.data.filters import FilterConfig, FrameFilter, PersonDetector
from vlv.data.ingest.decode import SkipVideo, decodable_path, iter_samples
from vlv.data.store import VideoFileWriter, VideoInfo
from vlv.data.store.jpegshard import IDX_SUFFIX
from vlv.fileio import config_hash, file_sha256

MIN_SEGMENT = 2  # frames in a stored segment: one transition at least
# In every content hash and in the V_yt stage key: 2 = a file's kept frames are stored as contiguous
# segments (a cache of the earlier layout, one video per file spanning its gaps, is not reused).
INGEST_LAYOUT = 2
# In every content hash (not in the V_yt stage key): "pts" = frames sampled by presentation time
# (`decode.TimeSampler`), so a store resumed from the earlier frame-count sampling samples its files
# again (identical frames for a constant frame rate; variable-frame-rate files are corrected).
SAMPLING = "pts"


@dataclass(frozen=True)
class IngestParams:
    """What every unit of work needs besides its file (picklable, sent to the workers)."""

    out_dir: str
    image_size: int
    sample_every_s: float
    filters: FilterConfig
    person_detector: PersonDetector | None
    min_frames: int
    codec: str
    quality: int
    done: dict[str, dict[str, Any]] = field(default_factory=dict)  # content hash -> stored segments
    weights: dict[str, str] = field(default_factory=dict)  # filter weights option -> "sha256:<hex>"

    def key_params(self) -> dict[str, Any]:
        """The settings a stored video's content hash covers (the store's codec is fixed per store);
        weights files are named by their content."""
        return {
            "image_size": self.image_size,
            "sample_every_s": self.sample_every_s,
            "filters": {**asdict(self.filters), **self.weights},
            "person_detector": getattr(self.person_detector, "__qualname__", None)
            if self.person_detector
            else None,
            "layout": INGEST_LAYOUT,
            "sampling": SAMPLING,
        }


def filter_weights(filters: FilterConfig) -> dict[str, str]:
    """The sha256 of each weights file the filters load, for content hashes."""
    out = {}
    for key in ("person_weights", "outdoor_weights"):
        path = getattr(filters, key)
        if path:
            out[key] = f"sha256:{file_sha256(path)}"
    return out


RESUMED_KEYS = ("fps", "duration_s", "sampled", "kept", "dropped", "frames_decoded", "truncated",
                "declared_frames", "frames_stored", "isolated", "time_gaps", "pts_irregularity")


def video_name(rel: str, sha: str) -> str:
    """Store name for a file: its relative path made filename-safe, plus a content-hash prefix."""
    stem = re.sub(r"[^A-Za-z0-9_.\-]+", "_", rel.replace(os.sep, "__")).strip("._") or "video"
    return f"{stem[:150]}-{sha[:10]}"


def segment_name(base: str, k: int) -> str:
    """Store name of segment k of the file named `base` (`video_name`)."""
    return f"{base}-s{k:03d}"


def segment_entry(video: VideoInfo) -> dict[str, Any]:
    """A segment as the manifest lists it."""
    return {"name": video.name, "frames": video.length, "start_s": video.info.get("start_s")}


class SegmentWriter:
    """Streams a file's kept frames into store videos, one per run of consecutive samples: `cut()` at
    each gap ends the current run, which is kept when it has MIN_SEGMENT frames and otherwise dropped
    (its frames counted in `isolated`)."""

    def __init__(self, params: IngestParams, base: str) -> None:
        self.params, self.base = params, base
        self.videos: list[VideoInfo] = []
        self.isolated = 0
        self._writer: VideoFileWriter | None = None
        self._times: list[float] = []
        self._idx: list[int] = []

    def append(self, rgb: np.ndarray, t: float, n: int) -> None:
        if self._writer is None:
            p = self.params
            self._writer = VideoFileWriter(p.out_dir, segment_name(self.base, len(self.videos)), views=1,
                                           image_size=p.image_size, codec=p.codec, quality=p.quality)
        self._writer.append(rgb[None])
        self._times.append(t)
        self._idx.append(n)

    def cut(self, content_hash: str) -> None:
        w, self._writer = self._writer, None
        if w is None:
            return
        try:
            if w.length < MIN_SEGMENT:
                self.isolated += w.length
                return
            meta = {"time_s": np.asarray(self._times, np.float32),
                    "frame_index": np.asarray(self._idx, np.int32)}
            info = {"segment": len(self.videos), "start_s": round(self._times[0], 4)}
            self.videos.append(w.finish(meta, info, content_hash=content_hash))
        finally:
            w.abort()
            self._times, self._idx = [], []

    def abort(self) -> None:
        """Remove what was written: the run in progress and the finished segments' files."""
        if self._writer is not None:
            self._writer.abort()
            self._writer = None
        for v in self.videos:
            remove_video_files(Path(self.params.out_dir), v)
        self.videos = []


def ingest_file(path: bytes, rel: str, params: IngestParams) -> tuple[dict[str, Any], list[VideoInfo]]:
    """One unit of work: the manifest record of one file and, when it was ingested, the index entries
    of its segments written under `params.out_dir` (not yet listed; the caller enters them)."""
    rec: dict[str, Any] = {"file": rel}
    try:
        st = os.stat(path)
        rec["size"] = st.st_size
        if not stat.S_ISREG(st.st_mode):  # a FIFO or device named like a video: reading could block
            raise SkipVideo("not a regular file")
        if rec["size"] == 0:
            raise SkipVideo("empty file (0 bytes)")
        sha = file_sha256(path)
    except OSError as e:
        rec.update(status="skipped", reason=f"unreadable: {e.strerror or e}")
        return rec, []
    except SkipVideo as e:
        rec.update(status="skipped", reason=str(e))
        return rec, []
    rec["sha256"] = sha
    key = config_hash({"file_sha256": sha, **params.key_params()})
    rec["content_hash"] = key
    old = params.done.get(key)
    if old is not None:
        rec.update(status="resumed", segments=old["segments"],
                   **{k: old["info"].get(k) for k in RESUMED_KEYS if k in old["info"]})
        return rec, []
    frame_filter = FrameFilter(params.filters, params.person_detector)
    stats: dict[str, Any] = {}
    segs = SegmentWriter(params, video_name(rel, sha))
    kept = 0
    try:
        with decodable_path(path) as p:
            samples = iter_samples(p, params.image_size, params.sample_every_s, frame_filter, stats)
            for rgb, t, n, gap in samples:
                if gap:
                    segs.cut(key)
                segs.append(rgb, t, n)
                kept += 1
        segs.cut(key)
        stored = sum(v.length for v in segs.videos)
        if stored == 0 or stored < params.min_frames:
            segs.abort()
            why = (f"only {kept} frame(s) kept after filtering" if kept < max(params.min_frames, MIN_SEGMENT)
                   else f"only {stored} of the {kept} kept frames lie in runs of >= {MIN_SEGMENT} "
                        "consecutive samples")
            rec.update(status="skipped", kept=kept, **stats,
                       reason=f"{why} (dropped {stats['dropped']}); need {max(params.min_frames, 1)}")
            return rec, []
        common = {"file": rel, "size": rec["size"], "sha256": sha, "kept": kept, "frames_stored": stored,
                  "isolated": segs.isolated, "segments": len(segs.videos), **stats}
        for v in segs.videos:  # the entries are not listed yet: their info can still be completed
            v.info.update(common)
        rec.update(status="ingested", kept=kept, frames_stored=stored, isolated=segs.isolated, **stats,
                   segments=[segment_entry(v) for v in segs.videos])
        return rec, segs.videos
    except SkipVideo as e:
        rec.update(status="skipped", reason=str(e))
    except cv2.error as e:
        rec.update(status="skipped", reason=f"decoder error: {e}")
    except OSError as e:  # a full disk or a file-size limit while writing: this video is not stored
        rec.update(status="skipped", reason=f"write failed: {e.strerror or e}")
    except BaseException:
        segs.abort()
        raise
    segs.abort()
    return rec, []


def remove_video_files(out: Path, video: VideoInfo) -> None:
    for rel in (video.shard, video.shard + IDX_SUFFIX, video.meta_file):
        (out / rel).unlink(missing_ok=True)
