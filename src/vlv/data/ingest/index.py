"""A store's index and manifest during ingestion: the lock several jobs share, what is already stored
(for resuming), entering and un-listing a file's segments, and the manifest with its per-part merge."""

from __future__ import annotations

import contextlib
import fcntl
import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from vlv.data.filters import DROP_REASONS
from vlv.data.ingest.segments import remove_video_files, segment_entry
from vlv.data.store import FrameStore, VideoInfo
from vlv.data.store.layout import INDEX_NAME
from vlv.fileio import atomic_write


def check_out_dir(out: Path, *, image_size: int, codec: str, source: str = "yt", views: int = 1) -> None:
    """Raise before anything is written when `out` cannot take this run's store: it (or a folder above
    it) is a file (NotADirectoryError), or it holds a store of another image size, codec, source or
    number of views (ValueError naming both values)."""
    for p in (out, *out.parents):
        if p.is_dir():
            break
        if p.exists() or p.is_symlink():
            where = "is a file" if p == out else f"lies under {p}, which is a file"
            raise NotADirectoryError(f"OUT_DIR {out} {where}, not a folder; nothing was written")
    if not (out / INDEX_NAME).is_file():
        return
    store = FrameStore(out)
    for key, have, want in (("image_size", store.image_size, image_size), ("codec", store.codec, codec),
                            ("source", store.source, source), ("views", store.views, views)):
        if have != want:
            raise ValueError(
                f"OUT_DIR {out} holds a store with {key}={have}, this run asks for {key}={want}; nothing "
                f"was written: ingest into another OUT_DIR, or pass {key}={have} to add to this store")


@contextlib.contextmanager
def index_lock(out_dir: Path) -> Iterator[None]:
    """An exclusive lock on a store's index, for jobs that add to one store at once."""
    with open(out_dir / ".index.lock", "a+b") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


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


def enter_segments(store: FrameStore, out: Path, videos: list[VideoInfo]) -> None:
    """List a file's segments in one index write, un-listing (and deleting) what the store held of
    the same file (path and content) before: segments from other settings, or the one video of the
    earlier layout. Copies of the file under other paths are left to the duplicate rule."""
    base = videos[0].name.rsplit("-s", 1)[0]
    names = {v.name for v in videos}
    for v in store.videos:
        if v.name not in names and (v.name == base or re.fullmatch(re.escape(base) + r"-s\d{3,}", v.name)):
            remove_video_files(out, store.remove(v.name, commit=False))
    for v in videos:
        store.add(v, commit=False)
    store.commit()


def unlist(store: FrameStore, out: Path, name: str | None) -> None:
    if name is not None and name in store:
        remove_video_files(out, store.remove(name))


def merge_parts(out: Path, root: Path, params: dict[str, Any], manifest: dict[str, Any], part: int,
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
    merged = build_manifest(root, params, records, manifest["unreadable_folders"])
    merged.update(symlinked_folders=manifest["symlinked_folders"], store=manifest["store"],
                  parts={"of": parts, "done": sorted(found)})
    return merged


def build_manifest(
    root: Path, params: dict[str, Any], records: list[dict[str, Any]], unreadable: list[dict[str, str]]
) -> dict[str, Any]:
    """The manifest of `records` (one per file) and its totals: counts per status, frames kept and
    stored, segments, isolated frames, drops per reason, variable-frame-rate files (`vfr_files`) and
    the segment splits at holes in the timestamps (`time_gaps`) of the stored files."""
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
        "vfr_files": sum(bool((r.get("pts_irregularity") or {}).get("vfr")) for r in records),
        "time_gaps": sum(int(r.get("time_gaps") or 0) for r in records if r.get("segments")),
    }
