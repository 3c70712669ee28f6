"""Parallel ingestion: 2 worker processes and parts submitted as jobs (submitit's local executor)
give the store and manifest of one sequential run; a crashed decoder costs only its own file."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from vlv.data.filters import FilterConfig
from vlv.data.ingest import ingest_videos
from vlv.data.sources.videofile import Mp4Writer, write_pattern_video
from vlv.data.store import FrameStore

REPO = Path(__file__).resolve().parents[1]
NO_FILTERS = FilterConfig(dark_threshold=0, blur_threshold=0, duplicate_threshold=0)


def corpus(d: Path) -> Path:
    for k in range(5):
        write_pattern_video(d / f"sub{k % 2}" / f"tour{k}.mp4", seconds=4.5 + k, fps=30, size=(96, 72),
                            seed=k)
    (d / "broken.mp4").write_text("not a video")
    return d


def summary(out: Path) -> tuple[list, list]:
    st = FrameStore(out)
    videos = sorted((v.name, v.length, v.frames_sha256, v.hash) for v in st.videos)
    man = json.loads((out / "manifest.json").read_text())
    files = [(r["file"], r["status"], r.get("kept"), r.get("name")) for r in man["files"]]
    return videos, files


def test_two_workers_and_jobs_equal_one_sequential_run(tmp_path):
    src = corpus(tmp_path / "v")
    ingest_videos(src, tmp_path / "seq", image_size=16, workers=0, progress=False, filters=NO_FILTERS)
    ingest_videos(src, tmp_path / "par", image_size=16, workers=2, progress=False, filters=NO_FILTERS)
    assert summary(tmp_path / "par") == summary(tmp_path / "seq")
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    r = subprocess.run([sys.executable, "-m", "vlv.data.ingest", str(src), str(tmp_path / "jobs"),
                        "image_size=16", "parts=3", "launcher=local", "workers=0", "filters.dark_threshold=0",
                        "filters.blur_threshold=0", "filters.duplicate_threshold=0"],
                       capture_output=True, text=True, env=env, timeout=300, cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert summary(tmp_path / "jobs") == summary(tmp_path / "seq")
    man = json.loads((tmp_path / "jobs" / "manifest.json").read_text())
    assert man["parts"] == {"of": 3, "done": [0, 1, 2]} and man["counts"] == {"ingested": 5, "skipped": 1}


def crash_on_red(rgb: np.ndarray) -> float:
    """A person detector (a user hook) that dies with SIGSEGV on a red frame, as a broken decoder would."""
    if rgb[..., 0].mean() > 200 and rgb[..., 1].mean() < 50:
        os.kill(os.getpid(), signal.SIGSEGV)
    return 0.0


def test_a_crashing_worker_costs_only_its_file(tmp_path):
    src = corpus(tmp_path / "v")
    with Mp4Writer(src / "red.mp4", 30, (64, 64)) as w:
        for _ in range(120):
            w.write(np.tile(np.array([250, 10, 10], np.uint8), (64, 64, 1)))
    st = ingest_videos(src, tmp_path / "out", image_size=16, workers=2, progress=False, filters=NO_FILTERS,
                       person_detector=crash_on_red)
    files = {r["file"]: r for r in st.info["manifest"]["files"]}
    assert files["red.mp4"]["status"] == "skipped" and "crashed" in files["red.mp4"]["reason"]
    assert sum(r["status"] == "ingested" for r in files.values()) == 5 and len(st.videos) == 5


def hang_on_red(rgb: np.ndarray) -> float:
    """A person detector (a user hook) that never returns on a red frame, as a stuck decoder would."""
    if rgb[..., 0].mean() > 200 and rgb[..., 1].mean() < 50:
        time.sleep(3600)
    return 0.0


def test_a_hanging_file_times_out_and_the_rest_is_ingested(tmp_path):
    src = corpus(tmp_path / "v")
    with Mp4Writer(src / "red.mp4", 30, (64, 64)) as w:
        for _ in range(120):
            w.write(np.tile(np.array([250, 10, 10], np.uint8), (64, 64, 1)))
    t0 = time.monotonic()
    st = ingest_videos(src, tmp_path / "out", image_size=16, workers=2, progress=False, filters=NO_FILTERS,
                       person_detector=hang_on_red, file_timeout_s=8)
    assert time.monotonic() - t0 < 60
    files = {r["file"]: r for r in st.info["manifest"]["files"]}
    assert files["red.mp4"]["status"] == "skipped" and "timed out after 8 s" in files["red.mp4"]["reason"]
    assert sum(r["status"] == "ingested" for r in files.values()) == 5 and len(st.videos) == 5


def test_duplicates_resolve_to_the_first_file_whatever_finishes_first(tmp_path):
    src = tmp_path / "v"
    write_pattern_video(src / "a.mp4", seconds=12, fps=30, size=(160, 120), seed=3)
    shutil.copy(src / "a.mp4", src / "b_copy.mp4")
    (src / "c.mp4").write_bytes(b"")
    ingest_videos(src, tmp_path / "seq", image_size=16, workers=0, progress=False)
    for k in range(3):  # the two copies race in two workers
        ingest_videos(src, tmp_path / f"par{k}", image_size=16, workers=2, progress=False)
        assert summary(tmp_path / f"par{k}") == summary(tmp_path / "seq")
        assert sorted(p.name for p in (tmp_path / f"par{k}" / "videos").iterdir()) == sorted(
            p.name for p in (tmp_path / "seq" / "videos").iterdir())
    man = json.loads((tmp_path / "seq" / "manifest.json").read_text())
    files = {r["file"]: r["status"] for r in man["files"]}
    assert files == {"a.mp4": "ingested", "b_copy.mp4": "skipped", "c.mp4": "skipped"}
