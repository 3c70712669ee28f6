"""`python -m vlv.data.ingest VIDEO_DIR OUT_DIR [key=value ...]`: ingest a folder of videos into a frame store
(`vlv.data.ingest.ingest_videos`), locally or as a sweep of jobs (`vlv.data.ingest.jobs`), and print
a summary table."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from vlv.data.filters import FilterConfig, load_person_detector
from vlv.data.ingest import ingest_videos
from vlv.data.ingest.jobs import submit_ingest
from vlv.data.store import FrameStore
from vlv.paths import conf_file

CLI_DEFAULTS: dict[str, Any] = {
    "image_size": 64,  # scale=small; 224 is the paper's
    "workers": 1,
    "codec": "npy",
    "quality": 90,
    "part": 0,
    "parts": 1,
    "progress": True,
    "file_timeout_s": 0.0,  # > 0: skip a file whose decoding takes longer (needs workers >= 1)
    "launcher": None,  # local | slurm: submit the parts as jobs (vlv.data.ingest.jobs)
    "slurm": {},       # submitit executor parameters, e.g. slurm_partition, timeout_min, cpus_per_task
}


def cli_config(overrides: list[str]) -> dict[str, Any]:
    """`conf/dataset/yt.yaml` (less `name`/`video_dir`) plus CLI_DEFAULTS, with `key=value` overrides
    (OmegaConf dotlist syntax: `filters.blur_threshold=0`, `extensions=[mp4,mkv]`)."""
    base = conf_file("dataset", "yt")
    for k in ("name", "video_dir", "split"):
        base.pop(k, None)
    merged: dict[str, Any] = {**base, **CLI_DEFAULTS}
    cfg = OmegaConf.merge(merged, OmegaConf.from_dotlist(overrides))
    out = OmegaConf.to_container(cfg)
    assert isinstance(out, dict)
    unknown = sorted(str(k) for k in set(out) - set(base) - set(CLI_DEFAULTS))
    if unknown:
        known = sorted(set(base) | set(CLI_DEFAULTS))
        raise SystemExit(f"unknown option(s) {unknown}; expected some of {known}")
    return out  # type: ignore[return-value]


def summary_table(manifest: dict[str, Any], seconds: float) -> str:
    """The end-of-run table: one line per file (status, kept frames, duration, reason) and totals."""
    rows = [("file", "status", "kept", "video s", "reason")]
    for r in manifest["files"]:
        dur = r.get("duration_s")
        reason = str(r.get("reason", ""))
        if not reason and r.get("truncated"):  # kept what decodes, but say so
            reason = f"truncated? decoded {r.get('frames_decoded')} of {r.get('declared_frames')} frames"
        timing = r.get("pts_irregularity") or {}
        if not reason and timing.get("vfr"):  # sampled by time all the same; say how irregular
            reason = (f"VFR: frame intervals up to {timing['max_deviation_s']:.3f} s off the "
                      f"median, {timing['gaps']} gap(s), {r.get('time_gaps', 0)} split(s)")
        kept = str(r.get("kept", ""))
        if r.get("segments"):  # stored frames in how many segments, when that differs from kept
            n, stored = len(r["segments"]), r.get("frames_stored", 0)
            kept += f" ({stored} in {n} segments)" if n > 1 or stored != r.get("kept") else ""
        rows.append((r["file"], r["status"], kept, f"{dur:.1f}" if dur else "", reason[:80]))
    for u in manifest["unreadable_folders"]:
        rows.append((u["folder"] + "/", "skipped", "", "", f"unreadable folder: {u['reason']}"))
    widths = [min(max(len(row[c]) for row in rows), 60) for c in range(4)]
    lines = ["  ".join(row[c][:60].ljust(widths[c]) for c in range(4)) + "  " + row[4] for row in rows]
    video_s = sum(float(r.get("duration_s") or 0) for r in manifest["files"] if r["status"] == "ingested")
    counts = ", ".join(f"{k} {v}" for k, v in sorted(manifest["counts"].items()))
    stored = f"{manifest.get('frames_stored', 0)} stored in {manifest.get('segments', 0)} segments"
    lines.append(f"{counts}; {manifest['frames_kept']} frames kept, {stored}; dropped {manifest['dropped']}; "
                 f"{seconds:.1f} s wall, {video_s / max(seconds, 1e-9):.1f} video-seconds per second")
    return "\n".join(lines)


def _version(path: Path) -> tuple[int, int, int] | None:
    """Which file is at `path` (device, inode, mtime), None when there is none; a file written
    atomically (a new inode renamed into place) is another version even within one clock tick."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_dev, st.st_ino, st.st_mtime_ns


def main(argv: list[str] | None = None) -> int:
    """`python -m vlv.data.ingest VIDEO_DIR OUT_DIR [key=value ...]`: ingest a folder of videos into
    a frame store (options of `conf/dataset/yt.yaml` plus image_size, workers, codec=npy|jpeg,
    quality, part/parts, launcher=local|slurm with slurm.* executor options to submit the parts as
    jobs), print a summary table, and write OUT_DIR/manifest.json. Exit status 0 when
    any frame is stored, 1 otherwise. Point an experiment at the result with `+dataset.store_dir=OUT_DIR`."""
    ap = argparse.ArgumentParser(prog="python -m vlv.data.ingest", description=main.__doc__)
    ap.add_argument("video_dir", metavar="VIDEO_DIR", type=os.fsencode)
    ap.add_argument("out_dir", metavar="OUT_DIR", type=os.fsencode)
    ap.add_argument("overrides", nargs="*", help="key=value options, e.g. image_size=224 workers=2")
    args = ap.parse_args(argv)
    cfg = cli_config(args.overrides)
    t0 = time.perf_counter()
    kwargs: dict[str, Any] = {
        "image_size": int(cfg["image_size"]),
        "sample_every_s": float(cfg["sample_every_s"]),
        "filters": FilterConfig.from_mapping(cfg.get("filters")),
        "person_detector": load_person_detector(cfg.get("person_detector")),
        "extensions": tuple(cfg["extensions"]),
        "min_frames": int(cfg["min_frames"]),
        "workers": int(cfg["workers"]),
        "codec": str(cfg["codec"]),
        "quality": int(cfg["quality"]),
        "file_timeout_s": float(cfg["file_timeout_s"]),
    }
    video_dir, out_dir = os.fsdecode(args.video_dir), os.fsdecode(args.out_dir)
    manifest_path = Path(out_dir) / "manifest.json"
    before = _version(manifest_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the table below gives every reason once
        try:
            if cfg["launcher"]:
                submit_ingest(video_dir, out_dir, int(cfg["parts"]), cluster=str(cfg["launcher"]),
                              executor_params=dict(cfg["slurm"] or {}), **kwargs)
                if FrameStore(out_dir).total_frames == 0:
                    raise ValueError(f"no frames kept from the videos under {video_dir}")
            else:
                ingest_videos(video_dir, out_dir, part=int(cfg["part"]), parts=int(cfg["parts"]),
                              progress=bool(cfg["progress"]) and sys.stderr.isatty(), **kwargs)
            failed = None
        except (ValueError, FileNotFoundError, NotADirectoryError, PermissionError) as e:
            failed = str(e)
    if _version(manifest_path) not in (None, before):  # this run's manifest, not one an earlier run left
        print(summary_table(json.loads(manifest_path.read_text()), time.perf_counter() - t0))
        print(f"manifest: {manifest_path}")
    if failed:
        print(f"error: {failed}", file=sys.stderr)
        return 1
    return 0
