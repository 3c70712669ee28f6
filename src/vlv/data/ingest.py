"""Real-video ingestion (the V_yt path): any folder of video files -> a frame store.

`ingest_videos(video_dir, out_dir, image_size=..)` walks `video_dir` recursively for .mp4, .avi,
.mov, .mkv and .webm files, decodes each sequentially (`grab()` every frame, `retrieve()` only the
wanted ones, one every `sample_every_s` seconds; no seeking), centre-crops each sampled frame to a
square, resizes it to `image_size`, applies the frame filters (`vlv.data.filters`) and stores the
kept frames as one video (views = 1, RGB) with meta `time_s` and `frame_index`.

A manifest (store info `manifest`, and `<out_dir>/manifest.json`) records per file: name, size,
sha256, duration, fps, frames sampled and kept, drops per reason, and status (`ingested`,
`resumed`, `skipped` with the reason). Bad files (corrupt, truncated, empty, not a video, zero
fps, shorter than one sample interval) are skipped with a warning naming the file and the reason;
unreadable folders likewise. Resume: a file whose content hash is already stored is not decoded
again. Nothing here reads walkthrough sidecars (`*.traj.json`).
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import warnings
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm.auto import tqdm

from vlv.data.fileio import atomic_write, config_hash, file_sha256
from vlv.data.filters import DROP_REASONS, FilterConfig, FrameFilter, PersonDetector
from vlv.data.store import FrameStore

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


def find_videos(
    video_dir: str | os.PathLike[str], extensions: Iterable[str] = VIDEO_EXTENSIONS
) -> tuple[list[Path], list[dict[str, str]]]:
    """Video files under `video_dir` (recursive, sorted; hidden files such as unfinished writes are
    ignored) and the folders that could not be read."""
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
    for dirpath, dirnames, filenames in os.walk(root, onerror=onerror):
        dirnames.sort()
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


def sample_video(
    path: Path, image_size: int, sample_every_s: float, frame_filter: FrameFilter
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
    """Decode `path` sequentially and return kept frames (T, S, S, 3) RGB, their times and indices,
    and stats (fps, duration_s, frames_decoded, sampled, dropped per reason, truncated)."""
    cap = cv2.VideoCapture(str(path))
    try:
        if not cap.isOpened():
            raise SkipVideo("cannot be opened as a video (corrupt, truncated or not a video file)")
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        if not math.isfinite(fps) or fps <= 0:
            raise SkipVideo(f"reports {fps} fps")
        declared = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        step = sample_every_s * fps
        frame_filter.reset()
        kept, times, idx = [], [], []
        dropped = dict.fromkeys(DROP_REASONS, 0)
        n, k, sampled = 0, 0, 0
        next_wanted = 0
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
                        kept.append(square_resize(crop, image_size))
                        times.append(n / fps)
                        idx.append(n)
                    else:
                        dropped[reason] += 1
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
    stats = {
        "fps": fps,
        "duration_s": duration,
        "frames_decoded": n,
        "sampled": sampled,
        "dropped": dropped,
        "truncated": bool(declared > 0 and n < 0.95 * declared),
    }
    if stats["truncated"]:
        warnings.warn(f"{path}: decoded {n} of {declared} declared frames (truncated?)", stacklevel=2)
    frames = np.stack(kept) if kept else np.zeros((0, image_size, image_size, 3), np.uint8)
    return frames, np.asarray(times, np.float32), np.asarray(idx, np.int32), stats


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
) -> FrameStore:
    """Ingest every video under `video_dir` into the frame store at `out_dir` (see module doc).

    Raises FileNotFoundError for a missing `video_dir` and ValueError when no video is found or
    no frames at all are kept (after writing the manifest; earlier videos stay intact).
    """
    if sample_every_s <= 0:
        raise ValueError(f"sample_every_s must be positive, got {sample_every_s}")
    if image_size <= 0:
        raise ValueError(f"image_size must be positive, got {image_size}")
    filters = filters or FilterConfig()
    files, unreadable = find_videos(video_dir, extensions)
    root = Path(video_dir)
    params = {
        "image_size": image_size,
        "sample_every_s": sample_every_s,
        "filters": asdict(filters),
        "person_detector": getattr(person_detector, "__qualname__", None) if person_detector else None,
    }
    store = FrameStore.create(out_dir, source="yt", image_size=image_size, views=1)
    by_hash = {v.hash: v for v in store.videos}
    frame_filter = FrameFilter(filters, person_detector)
    records: list[dict[str, Any]] = []
    seen: set[str] = set()
    bar = tqdm(files, desc="ingest videos", unit="video", dynamic_ncols=True)
    for path in bar:
        rel = str(path.relative_to(root))
        rec: dict[str, Any] = {"file": rel}
        try:
            rec["size"] = path.stat().st_size
            if rec["size"] == 0:
                raise SkipVideo("empty file (0 bytes)")
            sha = file_sha256(path)
        except OSError as e:
            rec.update(status="skipped", reason=f"unreadable: {e.strerror or e}")
        except SkipVideo as e:
            rec.update(status="skipped", reason=str(e))
        else:
            rec["sha256"] = sha
            key = config_hash({"file_sha256": sha, **params})
            name = video_name(rel, sha)
            old = by_hash.get(key)
            if key in seen:
                rec.update(status="skipped", reason="duplicate of another file in this folder")
            elif old is not None and store.has(old.name, key):
                rec.update(
                    status="resumed",
                    name=old.name,
                    **{k: old.info.get(k) for k in ("fps", "duration_s", "sampled", "kept", "dropped")},
                )
            else:
                try:
                    frames, times, idx, stats = sample_video(path, image_size, sample_every_s, frame_filter)
                except SkipVideo as e:
                    rec.update(status="skipped", reason=str(e))
                except cv2.error as e:
                    rec.update(status="skipped", reason=f"decoder error: {e}")
                else:
                    if len(frames) < min_frames:
                        rec.update(
                            status="skipped",
                            kept=0,
                            **stats,
                            reason=f"only {len(frames)} frame(s) kept after filtering "
                            f"(dropped {stats['dropped']}); need {min_frames}",
                        )
                    else:
                        info = {"file": rel, "size": rec["size"], "sha256": sha, "kept": len(frames), **stats}
                        store.write_video(
                            name,
                            frames[:, None],
                            {"time_s": times, "frame_index": idx},
                            info,
                            content_hash=key,
                        )
                        rec.update(status="ingested", name=name, kept=len(frames), **stats)
            seen.add(key)
        if rec["status"] == "skipped":
            warnings.warn(f"skipping video {path}: {rec['reason']}", stacklevel=2)
        records.append(rec)
        bar.set_postfix(frames=store.total_frames)
    bar.close()
    manifest = _manifest(root, params, records, unreadable)
    store.set_info(manifest=manifest)
    atomic_write(Path(out_dir) / "manifest.json", lambda f: f.write(json.dumps(manifest, indent=1).encode()))
    if not files:
        raise ValueError(f"no video files ({', '.join(VIDEO_EXTENSIONS)}) found under {root}")
    if store.total_frames == 0:
        raise ValueError(
            f"no frames kept from the {len(files)} video file(s) under {root}; "
            f"see {Path(out_dir) / 'manifest.json'}"
        )
    return store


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
        "dropped": dropped,
    }
