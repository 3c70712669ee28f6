"""Real-video ingestion (the V_yt path): any folder of video files -> a frame store.

`ingest_videos(video_dir, out_dir, image_size=..)` walks `video_dir` recursively for .mp4, .avi,
.mov, .mkv and .webm files, decodes each sequentially (`grab()` every frame, `retrieve()` only the
wanted ones, one every `sample_every_s` seconds of presentation time, by the frames' timestamps, so
variable-frame-rate files are sampled evenly: `decode.TimeSampler`; no seeking), centre-crops each
sampled frame to a square, resizes it to `image_size` and applies the frame filters
(`vlv.data.filters`: dark, blur, near-duplicate, and with local weights person and outdoor). Meta
`time_s` is each frame's presentation time.

Segments. Every consumer of a store (pairs, quadruples, pseudo-labels, trajectories, n-step
targets, returns, BC sequences) takes frames t and t+1 of a store video as one transition. A
file's kept frames are therefore stored as several videos, one per run of consecutive samples:
`<name>-s000`, `<name>-s001`, ... (views = 1, RGB, meta `time_s` and `frame_index`; info
`segment`, `segments`, `start_s` and the file's stats). A run ends wherever a sample was dropped
for a reason in `filters.SEGMENT_BREAKS` (dark, blur, person, outdoor) or could not be decoded, and
where consecutive samples lie more than `decode.MAX_GAP_INTERVALS` (2) intervals apart (a hole in
the timestamps; `time_gaps`); a near-duplicate does not end it (the kept frame it repeats stands
in for it). Runs of one frame (`MIN_SEGMENT` = 2) hold no transition and are not stored; the
manifest counts them (`isolated`).
This was chosen over a per-frame segment id because it keeps every consumer correct unchanged,
the official code's contiguous valid ranges being exactly what a store video already means
(only psi's training splits by video, on the interaction store; a split of V_yt would group a
file's segments by their `sha256` info).

A manifest (store info `manifest`, and `<out_dir>/manifest.json`) records per file: name, size,
sha256, duration, fps, frames sampled, kept (passed the filters), `frames_stored` (in segments) and
`isolated`, drops per reason, its `segments` (name, frames, start_s), `pts_irregularity` (how far
the frame intervals stray from their median, gaps, `vfr`), `time_gaps`, and status (`ingested`,
`resumed`, `skipped` with the reason). An `out_dir` that is a file, or that holds a store of another
image size or codec, is refused before anything is written (`index.check_out_dir`). Bad files
(corrupt, truncated, empty, not a video, zero fps, shorter than one sample interval, no run of two
kept frames, a decoder that crashes, a write that fails) are skipped with a warning naming the file
and the reason; unreadable folders likewise; symlinked folders are followed once (cycles are not)
and listed. Resume: a file whose content hash (file sha256, settings, filter weights' sha256,
`INGEST_LAYOUT`, `SAMPLING`) is stored with all its segments is not decoded again; entering a file's
segments replaces what the store held of the same file before (other settings, or the earlier
one-video layout). Nothing here reads walkthrough sidecars (`*.traj.json`).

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
import json
import os
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from vlv.data.filters import FilterConfig, PersonDetector
from vlv.data.ingest.decode import (
    VIDEO_EXTENSIONS,
    SkipVideo,
    display_name,
    find_videos,
    iter_samples,
    sample_video,
    square_resize,
)
from vlv.data.ingest.index import (
    build_manifest,
    check_out_dir,
    enter_segments,
    index_lock,
    merge_parts,
    remove_unlisted_segments,
    stored_files,
    unlist,
)
from vlv.data.ingest.segments import (
    INGEST_LAYOUT,
    MIN_SEGMENT,
    IngestParams,
    filter_weights,
    ingest_file,
    remove_video_files,
    segment_name,
    video_name,
)
from vlv.data.ingest.workers import run_units
from vlv.data.store import FrameStore
from vlv.fileio import atomic_write

__all__ = ["INGEST_LAYOUT", "MIN_SEGMENT", "VIDEO_EXTENSIONS", "IngestParams", "SkipVideo", "check_out_dir",
           "display_name", "filter_weights", "find_videos", "index_lock", "ingest_file", "ingest_videos",
           "iter_samples", "remove_unlisted_segments", "sample_video", "segment_name", "square_resize",
           "stored_files", "video_name"]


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
    Raises, before anything is written, NotADirectoryError when `out_dir` is a file and ValueError
    when it holds a store of another image size or codec (`check_out_dir`); FileNotFoundError for
    a missing `video_dir`; and ValueError when no video is found or no frames at all are kept
    (after writing the manifest; earlier videos stay intact).
    """
    if sample_every_s <= 0:
        raise ValueError(f"sample_every_s must be positive, got {sample_every_s}")
    if image_size <= 0:
        raise ValueError(f"image_size must be positive, got {image_size}")
    if not 0 <= part < parts:
        raise ValueError(f"part must be in [0, parts), got part={part} parts={parts}")
    filters = filters or FilterConfig()
    out = Path(out_dir)
    check_out_dir(out, image_size=image_size, codec=codec)
    links: list[dict[str, str]] = []
    files, unreadable = find_videos(video_dir, extensions, links)
    root = Path(video_dir)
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
    for i, rec, videos in run_units(mine, params, workers, file_timeout_s):
        key = rec.get("content_hash")
        if key is not None and rec["status"] in ("ingested", "resumed"):
            first = owner.get(key)
            if first is not None and first < i:  # a copy of an earlier file: drop it
                for v in videos:
                    remove_video_files(out, v)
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
                                unlist(store, out, s["name"])
                owner[key] = i
            else:
                owner[key] = i
        if videos:
            with index_lock(out) if parts > 1 else contextlib.nullcontext():
                if parts > 1:  # other parts add to the same index: start from what is on disk
                    store = FrameStore(out)
                enter_segments(store, out, videos)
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
    manifest = build_manifest(root, params.key_params(), ordered, unreadable)
    manifest["symlinked_folders"] = links
    manifest["store"] = {"codec": codec, **({"quality": quality} if codec != "npy" else {})}
    with index_lock(out):  # under the lock, so the last part to finish merges every part
        if parts > 1:
            manifest = merge_parts(out, root, params.key_params(), manifest, part, parts)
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
