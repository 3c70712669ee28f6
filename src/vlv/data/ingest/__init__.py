"""Real-video ingestion (the V_yt path): any folder of video files -> a frame store.

`ingest_videos(video_dir, out_dir, image_size=..)` walks `video_dir` recursively for .mp4, .avi,
.mov, .mkv and .webm files, decodes each sequentially (`grab()` every frame, `retrieve()` only the
wanted ones, one every `sample_every_s` seconds; no seeking), centre-crops each sampled frame to a
square, resizes it to `image_size` and applies the frame filters (`vlv.data.filters`: dark, blur,
near-duplicate, and with local weights person and outdoor).

Segments. Every consumer of a store (pairs, quadruples, pseudo-labels, trajectories, n-step
targets, returns, BC sequences) takes frames t and t+1 of a store video as one transition. A
file's kept frames are therefore stored as several videos, one per run of consecutive samples:
`<name>-s000`, `<name>-s001`, ... (views = 1, RGB, meta `time_s` and `frame_index`; info
`segment`, `segments`, `start_s` and the file's stats). A run ends wherever a sample was dropped
for a reason in `filters.SEGMENT_BREAKS` (dark, blur, person, outdoor) or could not be decoded; a
near-duplicate does not end it (the kept frame it repeats stands in for it). Runs of one frame
(`MIN_SEGMENT` = 2) hold no transition and are not stored; the manifest counts them (`isolated`).
This was chosen over a per-frame segment id because it keeps every consumer correct unchanged,
the official code's contiguous valid ranges being exactly what a store video already means
(only psi's training splits by video, on the interaction store; a split of V_yt would group a
file's segments by their `sha256` info).

A manifest (store info `manifest`, and `<out_dir>/manifest.json`) records per file: name, size,
sha256, duration, fps, frames sampled, kept (passed the filters), `frames_stored` (in segments)
and `isolated`, drops per reason, its `segments` (name, frames, start_s), and status (`ingested`,
`resumed`, `skipped` with the reason). Bad files (corrupt, truncated, empty, not a video, zero
fps, shorter than one sample interval, no run of two kept frames, a decoder that crashes, a write
that fails) are skipped with a warning naming the file and the reason; unreadable folders
likewise; symlinked folders are followed once (cycles are not) and listed. Resume: a file whose
content hash (file sha256, settings, filter weights' sha256, `INGEST_LAYOUT`) is stored with all
its segments is not decoded again; entering a file's segments replaces what the store held of the
same file before (other settings, or the earlier one-video layout). Nothing here reads
walkthrough sidecars (`*.traj.json`).

Each file is one unit of work (`ingest_file`): hash it, decode it, stream the kept frames into
the store's files. Units run in worker processes (`workers`, joblib's loky executor), so a file
that crashes the decoder (a segfault in FFmpeg or OpenCV) costs only its own manifest line; the
parent enters each finished file's segments in the index. File names that are not valid UTF-8
(or not ASCII) reach the decoder through a symlink with an ASCII name in a private temporary
folder. The same unit runs as one part of a cluster job (`part`/`parts`, `vlv.data.ingest.jobs`):
parts enter their videos under a file lock and each writes its own manifest part, merged into
`manifest.json`.

CLI: `python -m vlv.data.ingest VIDEO_DIR OUT_DIR [key=value ...]` (`vlv.data.ingest.cli.main`).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import math
import os
import re
import stat
import tempfile
import time
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm.auto import tqdm

from vlv.data.filters import DROP_REASONS, SEGMENT_BREAKS, FilterConfig, FrameFilter, PersonDetector
from vlv.data.jpegshard import IDX_SUFFIX
from vlv.data.store import FrameStore, VideoFileWriter, VideoInfo
from vlv.fileio import atomic_write, config_hash, file_sha256

log = logging.getLogger(__name__)
VIDEO_EXTENSIONS: tuple[str, ...] = (".mp4", ".avi", ".mov", ".mkv", ".webm")


class SkipVideo(Exception):
    """A video that cannot be ingested; the message is the reason."""


def square_resize(bgr_or_rgb: np.ndarray, size: int) -> np.ndarray:
    """Centre-crop to a square, then resize to `size` x `size` (area interpolation when shrinking)."""
    h, w = bgr_or_rgb.shape[:2]
    s = min(h, w)
    y0, x0 = (h - s) // 2, (w - s) // 2
    crop = bgr_or_rgb[y0 : y0 + s, x0 : x0 + s]
    interp = cv2.INTER_AREA if s > size else cv2.INTER_LINEAR
    return cv2.resize(crop, (size, size), interpolation=interp)


def display_name(path: str | os.PathLike[str]) -> str:
    """A path as printable text: bytes that are not UTF-8 appear as backslash escapes (`\\xff`)."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


def find_videos(
    video_dir: str | os.PathLike[str],
    extensions: Iterable[str] = VIDEO_EXTENSIONS,
    symlinks: list[dict[str, Any]] | None = None,
) -> tuple[list[Path], list[dict[str, str]]]:
    """Video files under `video_dir` (recursive, sorted; hidden files such as unfinished writes are
    ignored) and the folders that could not be read. Symlinked folders are followed unless they
    lead back to a folder already walked; each is appended to `symlinks` (folder, target, followed)."""
    root = Path(video_dir)
    if not root.exists():
        raise FileNotFoundError(f"video_dir {root} does not exist")
    if not root.is_dir():
        raise NotADirectoryError(f"video_dir {root} is not a folder")
    exts = {e.lower() if e.startswith(".") else "." + e.lower() for e in extensions}
    unreadable: list[dict[str, str]] = []

    def onerror(err: OSError) -> None:
        unreadable.append({"folder": str(err.filename), "reason": err.strerror or str(err)})
        warnings.warn(f"skipping unreadable folder {err.filename}: {err.strerror or err}", stacklevel=2)

    found: list[Path] = []
    seen = {os.path.realpath(root)}
    for dirpath, dirnames, filenames in os.walk(root, onerror=onerror, followlinks=True):
        dirnames.sort()
        for d in list(dirnames):
            full = os.path.join(dirpath, d)
            if os.path.islink(full):
                real = os.path.realpath(full)
                followed = real not in seen and not any(real.startswith(s + os.sep) for s in seen)
                if symlinks is not None:
                    symlinks.append({"folder": display_name(os.path.relpath(full, root)),
                                     "target": display_name(real), "followed": followed})
                if not followed:
                    dirnames.remove(d)
                    continue
            seen.add(os.path.realpath(full))
        found.extend(
            Path(dirpath) / f
            for f in sorted(filenames)
            if Path(f).suffix.lower() in exts and not f.startswith(".")
        )
    return found, unreadable


def video_name(rel: str, sha: str) -> str:
    """Store name for a file: its relative path made filename-safe, plus a content-hash prefix."""
    stem = re.sub(r"[^A-Za-z0-9_.\-]+", "_", rel.replace(os.sep, "__")).strip("._") or "video"
    return f"{stem[:150]}-{sha[:10]}"


def iter_samples(
    path: str, image_size: int, sample_every_s: float, frame_filter: FrameFilter, stats: dict[str, Any]
) -> Iterator[tuple[np.ndarray, float, int, bool]]:
    """Decode `path` sequentially and yield each kept frame (S, S, 3) RGB with its time, its index
    and whether a gap precedes it (a sample since the previous kept frame was dropped for a reason in
    `SEGMENT_BREAKS` or could not be decoded), one frame in memory at a time; `stats` is filled in
    (fps, duration_s, frames_decoded, sampled, dropped per reason, truncated) and is complete when
    the iterator is exhausted."""
    cap = cv2.VideoCapture(path)
    try:
        if not cap.isOpened():
            raise SkipVideo("cannot be opened as a video (corrupt, truncated or not a video file)")
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        if not math.isfinite(fps) or fps <= 0:
            raise SkipVideo(f"reports {fps} fps")
        declared = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        step = sample_every_s * fps
        frame_filter.reset()
        dropped = dict.fromkeys(DROP_REASONS, 0)
        n, k, sampled = 0, 0, 0
        next_wanted = 0
        gap = False
        while cap.grab():
            if n == next_wanted:
                ok, bgr = cap.retrieve()
                if ok and bgr is not None:
                    sampled += 1
                    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
                    h, w = rgb.shape[:2]
                    s = min(h, w)
                    crop = rgb[(h - s) // 2 : (h - s) // 2 + s, (w - s) // 2 : (w - s) // 2 + s]
                    reason = frame_filter.check(crop)
                    if reason is None:
                        yield square_resize(crop, image_size), n / fps, n, gap
                        gap = False
                    else:
                        dropped[reason] += 1
                        gap = gap or reason in SEGMENT_BREAKS
                else:
                    gap = True
                k += 1
                next_wanted = round(k * step)
            n += 1
    finally:
        cap.release()
    if n == 0:
        raise SkipVideo("no decodable frames (empty or corrupt file)")
    duration = n / fps
    if duration < sample_every_s:
        raise SkipVideo(f"duration {duration:.2f} s is shorter than one sample interval ({sample_every_s} s)")
    stats.update(
        fps=fps,
        duration_s=duration,
        frames_decoded=n,
        sampled=sampled,
        dropped=dropped,
        truncated=bool(declared > 0 and n < 0.95 * declared),
        declared_frames=declared,
    )


@contextlib.contextmanager
def decodable_path(path: str | bytes | os.PathLike[Any]) -> Iterator[str]:
    """A path the decoder can open. OpenCV passes the name on as UTF-8 and crashes on names that are
    not valid UTF-8 (`tour\\xff.mkv`), so any name that is not plain ASCII is opened through a symlink
    with an ASCII name in a private temporary folder."""
    raw = os.fsencode(path)
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        text = None
    if text is not None and text.isprintable():
        yield text
        return
    ext = re.sub(rb"[^A-Za-z0-9]", b"", os.path.splitext(raw)[1]).decode() or "bin"
    with tempfile.TemporaryDirectory(prefix="vlv-ingest-") as d:
        link = os.path.join(d, f"video.{ext.lower()}")
        os.symlink(os.path.abspath(raw), os.fsencode(link))
        yield link


def sample_video(
    path: Path, image_size: int, sample_every_s: float, frame_filter: FrameFilter
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
    """All kept frames of `path` (T, S, S, 3) RGB with their times and indices, and the stats of
    `iter_samples` (holds the frames in memory, and ignores gaps; ingestion streams segments)."""
    stats: dict[str, Any] = {}
    kept, times, idx = [], [], []
    with decodable_path(path) as p:
        for rgb, t, n, _ in iter_samples(p, image_size, sample_every_s, frame_filter, stats):
            kept.append(rgb)
            times.append(t)
            idx.append(n)
    frames = np.stack(kept) if kept else np.zeros((0, image_size, image_size, 3), np.uint8)
    return frames, np.asarray(times, np.float32), np.asarray(idx, np.int32), stats


MIN_SEGMENT = 2  # frames in a stored segment: one transition at least
# In every content hash and in the V_yt stage key: 2 = a file's kept frames are stored as contiguous
# segments (a cache of the earlier layout, one video per file spanning its gaps, is not reused).
INGEST_LAYOUT = 2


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
                "declared_frames", "frames_stored", "isolated")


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
            _remove_video_files(Path(self.params.out_dir), v)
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


def _run_units(
    tasks: list[tuple[int, bytes, str]], params: IngestParams, workers: int, file_timeout_s: float = 0.0
) -> Iterator[tuple[int, dict[str, Any], list[VideoInfo]]]:
    """Run `ingest_file` over tasks, yielding (task index, record, video) as units finish.

    workers = 0 runs inline. Otherwise units run in loky worker processes with at most `workers` in
    flight; when a worker dies (a segfault in the decoder), the units that were in flight are run
    again one at a time, and the one that kills its worker alone is reported as a crash. A unit
    running longer than `file_timeout_s` (> 0) has its worker killed and is reported as timed out."""
    if workers <= 0:
        for i, path, rel in tasks:
            yield (i, *ingest_file(path, rel, params))
        return
    from concurrent.futures import FIRST_COMPLETED, wait

    # A private loky pool, not loky's process-wide reusable one: joblib (a hydra/launcher=joblib sweep,
    # or any joblib.Parallel in the same process) keeps its own executor in that same global slot and
    # breaks on finding ours there.
    from joblib.externals.loky import ProcessPoolExecutor
    from joblib.externals.loky.process_executor import BrokenProcessPool

    pending = list(reversed(tasks))
    suspects: list[tuple[int, bytes, str]] = []
    while pending or suspects:
        solo = bool(suspects)
        queue = [suspects.pop()] if solo else pending
        ex = ProcessPoolExecutor(max_workers=1 if solo else workers)
        running: dict[Any, tuple[int, bytes, str]] = {}
        started: dict[Any, float] = {}
        crashed = False
        while (queue or running) and not crashed:
            while queue and len(running) < (1 if solo else workers):
                t = queue.pop()
                fut = ex.submit(ingest_file, t[1], t[2], params)
                running[fut], started[fut] = t, time.monotonic()
            limit = None
            if file_timeout_s > 0:
                limit = max(0.0, min(started[f] for f in running) + file_timeout_s - time.monotonic())
            done, _ = wait(list(running), timeout=limit, return_when=FIRST_COMPLETED)
            if not done and limit is not None:  # a unit ran past its time: kill the workers
                late = min(running, key=lambda f: started[f])
                t = running.pop(late)
                ex.shutdown(wait=False, kill_workers=True)
                yield t[0], {"file": t[2], "status": "skipped",
                             "reason": f"decoder timed out after {file_timeout_s:g} s"}, []
                pending.extend(sorted(running.values(), key=lambda t: -t[0]))  # innocent: run again
                running.clear()
                break
            for fut in done:
                t = running.pop(fut)
                try:
                    rec, video = fut.result()
                except BrokenProcessPool as e:
                    crashed = True
                    if solo:
                        codes = re.search(r"exit codes of the workers are (\{[^}]*\})", str(e))
                        how = codes.group(1) if codes else str(e).splitlines()[0]
                        yield t[0], {"file": t[2], "status": "skipped",
                                     "reason": f"decoder crashed (worker process died: {how})"}, []
                    else:
                        suspects.append(t)
                    continue
                yield t[0], rec, video
        ex.shutdown(wait=not crashed, kill_workers=crashed)
        if crashed:
            suspects.extend(running.values())  # in flight when the pool broke: retried one at a time
            suspects.sort(key=lambda t: -t[0])


@contextlib.contextmanager
def index_lock(out_dir: Path) -> Iterator[None]:
    """An exclusive lock on a store's index, for jobs that add to one store at once."""
    with open(out_dir / ".index.lock", "a+b") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def ingest_videos(
    video_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    image_size: int,
    sample_every_s: float = 1.5,
    filters: FilterConfig | None = None,
    person_detector: PersonDetector | None = None,
    extensions: Iterable[str] = VIDEO_EXTENSIONS,
    min_frames: int = 2,
    workers: int = 1,
    codec: str = "npy",
    quality: int = 90,
    part: int = 0,
    parts: int = 1,
    progress: bool = True,
    file_timeout_s: float = 0.0,
) -> FrameStore:
    """Ingest every video under `video_dir` into the frame store at `out_dir` (see module doc).

    `workers`: decoding processes (0 = in this process, no crash isolation). `codec`/`quality`:
    the store format (`FrameStore.create`). `part`/`parts`: this job ingests files
    `part, part + parts, ...` of the sorted listing, for a cluster sweep over one store.
    `file_timeout_s` > 0: a file whose decoding takes longer is skipped (its worker is killed).
    Raises FileNotFoundError for a missing `video_dir` and ValueError when no video is found or
    no frames at all are kept (after writing the manifest; earlier videos stay intact).
    """
    if sample_every_s <= 0:
        raise ValueError(f"sample_every_s must be positive, got {sample_every_s}")
    if image_size <= 0:
        raise ValueError(f"image_size must be positive, got {image_size}")
    if not 0 <= part < parts:
        raise ValueError(f"part must be in [0, parts), got part={part} parts={parts}")
    filters = filters or FilterConfig()
    links: list[dict[str, str]] = []
    files, unreadable = find_videos(video_dir, extensions, links)
    root = Path(video_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with index_lock(out):
        store = FrameStore.create(
            out, source="yt", image_size=image_size, views=1, codec=codec, quality=quality
        )
        if parts == 1:  # no other job writes here: drop what a killed run left half-written
            store.remove_partial_files()
            remove_unlisted_segments(store)
    params = IngestParams(str(out), image_size, sample_every_s, filters, person_detector, min_frames,
                          codec, quality, stored_files(store), filter_weights(filters))
    mine = [(i, os.fsencode(p), display_name(p.relative_to(root))) for i, p in enumerate(files)
            if i % parts == part]
    records: dict[int, dict[str, Any]] = {}
    owner: dict[str, int] = {}  # content hash -> index of the file it was first taken from
    bar = tqdm(total=len(mine), desc="ingest videos", unit="video", dynamic_ncols=True, disable=not progress)
    for i, rec, videos in _run_units(mine, params, workers, file_timeout_s):
        key = rec.get("content_hash")
        if key is not None and rec["status"] in ("ingested", "resumed"):
            first = owner.get(key)
            if first is not None and first < i:  # a copy of an earlier file: drop it
                for v in videos:
                    _remove_video_files(out, v)
                rec.update(status="skipped", reason=f"duplicate of {records[first]['file']}")
                rec.pop("segments", None)
                videos = []
            elif first is not None:  # this file comes first: the later copy yields to it
                old = records[first].pop("segments", None) or []
                records[first].update(status="skipped", reason=f"duplicate of {rec['file']}")
                mine_now = {s["name"] for s in rec.get("segments", [])}
                if videos:
                    with index_lock(out) if parts > 1 else contextlib.nullcontext():
                        if parts > 1:
                            store = FrameStore(out)
                        for s in old:
                            if s["name"] not in mine_now:
                                _unlist(store, out, s["name"])
                owner[key] = i
            else:
                owner[key] = i
        if videos:
            with index_lock(out) if parts > 1 else contextlib.nullcontext():
                if parts > 1:  # other parts add to the same index: start from what is on disk
                    store = FrameStore(out)
                _enter(store, out, videos)
        records[i] = rec
        if rec["status"] == "skipped":
            warnings.warn(f"skipping video {rec['file']}: {rec['reason']}", stacklevel=2)
        elif rec.get("truncated"):
            warnings.warn(f"{rec['file']}: decoded {rec.get('frames_decoded')} of "
                          f"{rec.get('declared_frames')} declared frames (truncated?)", stacklevel=2)
        bar.update(1)
        bar.set_postfix(frames=store.total_frames)
    bar.close()
    ordered = [records[i] for i, _, _ in mine]
    for r in ordered:
        r.pop("content_hash", None)
    manifest = _manifest(root, params.key_params(), ordered, unreadable)
    manifest["symlinked_folders"] = links
    manifest["store"] = {"codec": codec, **({"quality": quality} if codec != "npy" else {})}
    with index_lock(out):  # under the lock, so the last part to finish merges every part
        if parts > 1:
            manifest = _merge_parts(out, root, params.key_params(), manifest, part, parts)
            store = FrameStore(out)
        store.set_info(manifest=manifest)
        atomic_write(out / "manifest.json", lambda f: f.write(json.dumps(manifest, indent=1).encode()))
    if not files:
        raise ValueError(f"no video files ({', '.join(VIDEO_EXTENSIONS)}) found under {root}")
    if store.total_frames == 0:
        raise ValueError(
            f"no frames kept from the {len(files)} video file(s) under {root}; "
            f"see {out / 'manifest.json'}"
        )
    return store


def stored_files(store: FrameStore) -> dict[str, dict[str, Any]]:
    """Content hash -> {"info", "segments"} of each file whose segments are all in the store, for
    resuming (a file with a segment missing, or stored in an earlier layout, is ingested again)."""
    by_hash: dict[str, list[VideoInfo]] = {}
    for v in store.videos:
        by_hash.setdefault(v.hash, []).append(v)
    done = {}
    for key, vs in by_hash.items():
        vs.sort(key=lambda v: int(v.info.get("segment", -1)))
        want = list(range(int(vs[0].info.get("segments", 0))))
        complete = bool(want) and [int(v.info.get("segment", -1)) for v in vs] == want
        if complete and all(store.has(v.name, key) for v in vs):
            done[key] = {"info": vs[0].info, "segments": [segment_entry(v) for v in vs]}
    return done


SEGMENT_FILE = re.compile(r"(.+-s\d{3,})\.(frames\.npy|meta\.npz|tar|tar\.idx\.npy)")


def remove_unlisted_segments(store: FrameStore) -> list[str]:
    """Delete segment files the index does not list: a worker killed mid-file (a decoder crash, a
    timeout) leaves the segments it had finished. Only safe while no other process writes here."""
    gone = []
    for sub in ("videos", "shards"):
        d = store.root / sub
        for p in sorted(d.iterdir()) if d.is_dir() else ():
            m = SEGMENT_FILE.fullmatch(p.name)
            if m and m.group(1) not in store:
                p.unlink(missing_ok=True)
                gone.append(p.name)
    return gone


def _enter(store: FrameStore, out: Path, videos: list[VideoInfo]) -> None:
    """List a file's segments in one index write, un-listing (and deleting) what the store held of
    the same file (path and content) before: segments from other settings, or the one video of the
    earlier layout. Copies of the file under other paths are left to the duplicate rule."""
    base = videos[0].name.rsplit("-s", 1)[0]
    names = {v.name for v in videos}
    for v in store.videos:
        if v.name not in names and (v.name == base or re.fullmatch(re.escape(base) + r"-s\d{3,}", v.name)):
            _remove_video_files(out, store.remove(v.name, commit=False))
    for v in videos:
        store.add(v, commit=False)
    store.commit()


def _unlist(store: FrameStore, out: Path, name: str | None) -> None:
    if name is not None and name in store:
        _remove_video_files(out, store.remove(name))


def _remove_video_files(out: Path, video: VideoInfo) -> None:
    for rel in (video.shard, video.shard + IDX_SUFFIX, video.meta_file):
        (out / rel).unlink(missing_ok=True)


def _merge_parts(out: Path, root: Path, params: dict[str, Any], manifest: dict[str, Any], part: int,
                 parts: int) -> dict[str, Any]:
    """Write this part's manifest and return the merge of every part written so far."""
    pdir = out / "manifests"
    pdir.mkdir(exist_ok=True)
    atomic_write(pdir / f"part-{part:05d}-of-{parts:05d}.json",
                 lambda f: f.write(json.dumps(manifest, indent=1).encode()))
    records: list[dict[str, Any]] = []
    found = []
    for p in sorted(pdir.glob(f"part-*-of-{parts:05d}.json")):
        m = json.loads(p.read_text())
        found.append(int(p.name.split("-")[1]))
        records.extend(m["files"])
    records.sort(key=lambda r: r["file"])
    merged = _manifest(root, params, records, manifest["unreadable_folders"])
    merged.update(symlinked_folders=manifest["symlinked_folders"], store=manifest["store"],
                  parts={"of": parts, "done": sorted(found)})
    return merged


def _manifest(
    root: Path, params: dict[str, Any], records: list[dict[str, Any]], unreadable: list[dict[str, str]]
) -> dict[str, Any]:
    counts: dict[str, int] = {}
    for r in records:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    dropped = dict.fromkeys(DROP_REASONS, 0)
    for r in records:
        for k, v in (r.get("dropped") or {}).items():
            dropped[k] = dropped.get(k, 0) + int(v)
    return {
        "video_dir": str(root),
        "params": params,
        "files": records,
        "unreadable_folders": unreadable,
        "counts": counts,
        "skipped": counts.get("skipped", 0) + len(unreadable),
        "frames_kept": sum(int(r.get("kept") or 0) for r in records),
        "frames_stored": sum(int(r.get("frames_stored") or 0) for r in records if r.get("segments")),
        "segments": sum(len(r.get("segments") or ()) for r in records),
        "isolated": sum(int(r.get("isolated") or 0) for r in records if r.get("segments")),
        "dropped": dropped,
    }
