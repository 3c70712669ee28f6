"""Decoding one video file: find the files, open each (an ASCII path for the decoder), and sample its
frames one at a time through the frame filters (`vlv.data.ingest` for the whole path)."""

from __future__ import annotations

import array
import collections
import contextlib
import math
import os
import re
import statistics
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


# A transition between consecutive samples longer than this many sample intervals (a hole in the
# timestamps: a paused recording, a cut-out stretch) is not stored: the segment ends there.
MAX_GAP_INTERVALS = 2.0
# A frame interval further than this from the median (and more than VFR_MIN_DEVIATION_S, so that a
# container's millisecond rounding is not variable frame rate) makes a file variable-frame-rate.
VFR_DEVIATION = 0.1
VFR_MIN_DEVIATION_S = 0.0015
_RECENT = 15  # frame intervals behind the running frame duration (their median)


# Matroska and WebM keep timestamps in whole milliseconds, and a container's nominal rate can be a
# little off (59.94006 for 60000/1001 fps): a time this close to a frame's nominal time is that time.
_ROUNDING_S = 0.001


class FrameClock:
    """Presentation times of the decoded frames, in seconds since the first one, from the decoder's
    timestamps (`CAP_PROP_POS_MSEC` after each `grab()`). A time within a millisecond (a container's
    rounding) of frame n's nominal time n / fps is that nominal time, so a constant-frame-rate file is
    timed, and sampled, exactly as counting frames did. A frame whose timestamp is missing or not
    after the previous one gets the previous time plus the running frame duration (`repaired`), so a
    file without timestamps is timed by its nominal fps."""

    def __init__(self, fps: float) -> None:
        self.nominal = 1.0 / fps
        self.times = array.array("d")  # 8 bytes a frame: 17 MB for ten hours at 60 fps
        self.repaired = 0
        self._t0: float | None = None
        self._recent: collections.deque[float] = collections.deque(maxlen=_RECENT)

    def frame_duration(self) -> float:
        """The median of the last frame intervals (the nominal 1/fps before there are any)."""
        return statistics.median(self._recent) if self._recent else self.nominal

    def tick(self, msec: float) -> float:
        """The time of the frame just grabbed, whose decoder timestamp is `msec`."""
        raw = msec / 1000.0 if math.isfinite(msec) else math.nan
        if not self.times:
            self._t0 = raw if math.isfinite(raw) else 0.0
            self.times.append(0.0)
            return 0.0
        assert self._t0 is not None
        t, prev = raw - self._t0, self.times[-1]
        nominal = len(self.times) * self.nominal
        if abs(t - nominal) <= _ROUNDING_S:
            t = nominal
        if math.isfinite(t) and t > prev:
            self._recent.append(t - prev)
        else:
            t = prev + self.frame_duration()
            self.repaired += 1
        self.times.append(t)
        return t

    def irregularity(self) -> dict[str, Any]:
        """How far the frame intervals stray from their median: the largest and the standard deviation
        of (interval - median) in seconds, the intervals longer than twice the median (`gaps`), the
        repaired timestamps, and whether the file is variable-frame-rate (`vfr`)."""
        d = np.diff(np.array(self.times, np.float64))
        if d.size == 0:
            return {"median_interval_s": self.nominal, "max_deviation_s": 0.0, "std_deviation_s": 0.0,
                    "gaps": 0, "repaired": self.repaired, "vfr": False}
        med = float(np.median(d))
        dev = d - med
        worst = float(np.abs(dev).max())
        return {
            "median_interval_s": round(med, 6),
            "max_deviation_s": round(worst, 6),
            "std_deviation_s": round(float(dev.std()), 6),
            "gaps": int((d > 2 * med).sum()),
            "repaired": self.repaired,
            "vfr": bool(worst > max(VFR_DEVIATION * med, VFR_MIN_DEVIATION_S)),
        }


_TIE_S = 1e-6  # times this close count as equal (float error of timestamp * time base)


class TimeSampler:
    """Which frames to sample, by presentation time: targets every `every_s` seconds from the first
    frame; a target takes the first frame at or after it less half a frame duration, that is the
    nearest frame for a constant frame rate (of two equally near, the even-numbered one, as Python's
    `round` chose when frames were sampled by count). A frame more than half a frame duration after
    its target (the video has no frame there) restarts the targets from itself, so the next
    transition again spans `every_s`."""

    def __init__(self, every_s: float) -> None:
        self.every = every_s
        self.target = 0.0
        self.last: float | None = None

    def wants(self, t: float, frame_s: float, n: int) -> bool:
        """Whether frame `n`, at `t`, is the one to sample for the current target."""
        edge = self.target - frame_s / 2
        if abs(t - edge) <= _TIE_S:  # halfway between the frame before the target and the next
            return n % 2 == 0
        return t > edge

    def take(self, t: float, frame_s: float) -> bool:
        """Sample the frame at `t`; True when a hole in the timestamps (more than MAX_GAP_INTERVALS
        intervals since the previous sample) precedes it."""
        hole = self.last is not None and t - self.last > MAX_GAP_INTERVALS * self.every
        late = t - self.target > frame_s / 2 + _TIE_S
        self.target = (t if late else self.target) + self.every
        self.last = t
        return hole


def iter_samples(
    path: str, image_size: int, sample_every_s: float, frame_filter: FrameFilter, stats: dict[str, Any]
) -> Iterator[tuple[np.ndarray, float, int, bool]]:
    """Decode `path` sequentially and yield each kept frame (S, S, 3) RGB with its presentation time
    (seconds since the first frame, `FrameClock`), its index and whether a gap precedes it (a sample
    since the previous kept frame was dropped for a reason in `SEGMENT_BREAKS` or could not be decoded,
    or the timestamps jump by more than MAX_GAP_INTERVALS sample intervals), one frame in memory at a
    time. Frames are sampled by time (`TimeSampler`), not by count, so variable-frame-rate files are
    sampled every `sample_every_s` seconds too. `stats` is filled in (fps, duration_s, frames_decoded,
    sampled, dropped per reason, time_gaps, pts_irregularity, truncated) and is complete when the
    iterator is exhausted."""
    cap = cv2.VideoCapture(path)
    try:
        if not cap.isOpened():
            raise SkipVideo("cannot be opened as a video (corrupt, truncated or not a video file)")
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        if not math.isfinite(fps) or fps <= 0:
            raise SkipVideo(f"reports {fps} fps")
        declared = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        clock, sampler = FrameClock(fps), TimeSampler(sample_every_s)
        frame_filter.reset()
        dropped = dict.fromkeys(DROP_REASONS, 0)
        n, sampled, time_gaps = 0, 0, 0
        gap = False
        while cap.grab():
            t = clock.tick(float(cap.get(cv2.CAP_PROP_POS_MSEC)))
            frame_s = clock.frame_duration()
            if sampler.wants(t, frame_s, n):
                if sampler.take(t, frame_s):
                    time_gaps += 1
                    gap = True
                ok, bgr = cap.retrieve()
                if ok and bgr is not None:
                    sampled += 1
                    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
                    h, w = rgb.shape[:2]
                    s = min(h, w)
                    crop = rgb[(h - s) // 2 : (h - s) // 2 + s, (w - s) // 2 : (w - s) // 2 + s]
                    reason = frame_filter.check(crop)
                    if reason is None:
                        yield square_resize(crop, image_size), t, n, gap
                        gap = False
                    else:
                        dropped[reason] += 1
                        gap = gap or reason in SEGMENT_BREAKS
                else:
                    gap = True
            n += 1
    finally:
        cap.release()
    if n == 0:
        raise SkipVideo("no decodable frames (empty or corrupt file)")
    timing = clock.irregularity()
    duration = clock.times[-1] + timing["median_interval_s"]
    if duration < sample_every_s:
        raise SkipVideo(f"duration {duration:.2f} s is shorter than one sample interval ({sample_every_s} s)")
    stats.update(
        fps=fps,
        duration_s=round(duration, 6),
        frames_decoded=n,
        sampled=sampled,
        dropped=dropped,
        time_gaps=time_gaps,
        pts_irregularity=timing,
        truncated=bool(declared > 0 and duration < 0.95 * declared / fps),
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
