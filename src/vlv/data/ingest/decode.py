"""Decoding one video file: find the files, open each (an ASCII path for the decoder), and sample its
frames one at a time through the frame filters (`vlv.data.ingest` for the whole path)."""

from __future__ import annotations

import contextlib
import math
import os
import re
import tempfile
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vlv.data.filters import DROP_REASONS, SEGMENT_BREAKS, FrameFilter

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
