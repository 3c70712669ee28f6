"""Real-video ingestion: sample counts, filters, resume, and every bad-input case on files written here."""

from __future__ import annotations

import json
import os
import shutil

import cv2
import numpy as np
import pytest

from vlv.data.filters import FilterConfig, FrameFilter, brightness, grey, load_person_detector, sharpness
from vlv.data.ingest import find_videos, ingest_videos
from vlv.data.store import FrameStore, file_sha256
from vlv.data.videofile import Mp4Writer, write_pattern_video

NO_FILTERS = FilterConfig(dark_threshold=0, blur_threshold=0, duplicate_threshold=0)


def expected_samples(n_frames: int, fps: float, every_s: float) -> int:
    step = every_s * fps
    return len([k for k in range(n_frames) if round(k * step) < n_frames])


def test_sample_count_matches_duration(tmp_path):
    write_pattern_video(tmp_path / "v" / "a.mp4", seconds=10, fps=30, size=(160, 120))
    write_pattern_video(tmp_path / "v" / "sub" / "b.avi", seconds=4, fps=24, size=(120, 160), fourcc="MJPG")
    st = ingest_videos(tmp_path / "v", tmp_path / "s", image_size=32)
    by_file = {v.info["file"]: v for v in st.videos}
    assert by_file["a.mp4"].length == expected_samples(300, 30, 1.5) == 7
    assert by_file[os.path.join("sub", "b.avi")].length == expected_samples(96, 24, 1.5) == 3
    f = st.frames(by_file["a.mp4"].name)
    assert f.shape == (7, 1, 32, 32, 3) and f.dtype == np.uint8
    times = st.meta(by_file["a.mp4"].name)["time_s"]
    np.testing.assert_allclose(times, np.arange(7) * 1.5, atol=1e-6)
    man = json.loads((tmp_path / "s" / "manifest.json").read_text())
    rec = next(r for r in man["files"] if r["file"] == "a.mp4")
    assert rec["status"] == "ingested" and rec["fps"] == 30 and rec["duration_s"] == pytest.approx(10.0)
    assert rec["sha256"] == file_sha256(tmp_path / "v" / "a.mp4") and rec["kept"] == 7
    assert rec["size"] == (tmp_path / "v" / "a.mp4").stat().st_size


def test_filters_known_answers():
    rng = np.random.default_rng(0)
    sharp = cv2.resize(
        rng.integers(0, 256, (20, 20, 3), dtype=np.uint8), (160, 160), interpolation=cv2.INTER_NEAREST
    )
    assert brightness(grey(sharp // 20, 160)) < 20
    assert sharpness(grey(cv2.GaussianBlur(sharp, (0, 0), 12), 160)) < 10 < sharpness(grey(sharp, 160))
    ff = FrameFilter(FilterConfig(), person_detector=lambda rgb: float(rgb[..., 0].mean() > 200))
    assert ff.check(sharp // 20) == "dark"
    assert ff.check(cv2.GaussianBlur(sharp, (0, 0), 12)) == "blur"
    assert ff.check(sharp) is None
    assert ff.check(sharp) == "duplicate"
    red = sharp.copy()
    red[..., 0] = 255
    assert ff.check(red) == "person"
    with pytest.raises(ValueError, match="unknown filter option"):
        FilterConfig.from_mapping({"dark": 3})
    assert load_person_detector("numpy:mean") is np.mean and load_person_detector(None) is None
    with pytest.raises(ValueError, match="package.module:function"):
        load_person_detector("numpy.mean")
    with pytest.raises(ValueError, match="cannot load"):
        load_person_detector("numpy:no_such_detector")


def test_filters_and_person_hook_counted_in_manifest(tmp_path):
    src = tmp_path / "v"
    with Mp4Writer(
        src / "static.mp4", 30, (96, 96)
    ) as w:  # one still image: all but one sample are duplicates
        img = cv2.resize(
            np.random.default_rng(1).integers(0, 256, (12, 12, 3), dtype=np.uint8),
            (96, 96),
            interpolation=cv2.INTER_NEAREST,
        )
        for _ in range(150):
            w.write(img)
    write_pattern_video(src / "moving.mp4", seconds=6, fps=30, size=(96, 96))
    calls = []

    def person(rgb):
        calls.append(rgb.shape)
        return 1.0 if len(calls) == 2 else 0.0  # the second frame checked "shows a person"

    with pytest.warns(UserWarning, match="static.mp4.*1 frame"):
        st = ingest_videos(src, tmp_path / "s", image_size=24, person_detector=person)
    man = st.info["manifest"]
    files = {r["file"]: r for r in man["files"]}
    assert files["static.mp4"]["status"] == "skipped" and "only 1 frame" in files["static.mp4"]["reason"]
    assert files["moving.mp4"]["status"] == "ingested"
    assert files["moving.mp4"]["dropped"]["person"] == 1 and files["moving.mp4"]["kept"] == 3
    # samples 0, [1 person], 2, 3: sample 0 is alone before the gap, 2 and 3 are one segment
    assert files["moving.mp4"]["isolated"] == 1 and files["moving.mp4"]["frames_stored"] == 2
    assert [s["frames"] for s in files["moving.mp4"]["segments"]] == [2]
    assert man["dropped"]["duplicate"] == 3 and [v.length for v in st.videos] == [2]


def _bad_inputs(src):
    write_pattern_video(src / "good.mp4", seconds=4, fps=30, size=(96, 72))
    data = (src / "good.mp4").read_bytes()
    (src / "truncated.mp4").write_bytes(data[: len(data) // 2])
    (src / "corrupt.mp4").write_bytes(
        np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes()
    )
    (src / "empty.mp4").write_bytes(b"")
    (src / "notes.mp4").write_text("this is a text file, not a video\n" * 50)
    write_pattern_video(src / "short.mp4", seconds=1.0, fps=30, size=(96, 72))
    (src / "readme.txt").write_text("ignored: not a video extension")


def test_bad_inputs_are_skipped_with_reasons(tmp_path):
    src = tmp_path / "v"
    _bad_inputs(src)
    with pytest.warns(UserWarning) as rec:
        st = ingest_videos(src, tmp_path / "s", image_size=24, filters=NO_FILTERS)
    messages = " ".join(str(w.message) for w in rec)
    files = {r["file"]: r for r in st.info["manifest"]["files"]}
    assert set(files) == {"good.mp4", "truncated.mp4", "corrupt.mp4", "empty.mp4", "notes.mp4", "short.mp4"}
    assert files["good.mp4"]["status"] == "ingested" and files["good.mp4"]["kept"] == 3
    assert "empty" in files["empty.mp4"]["reason"]
    assert "shorter than one sample interval" in files["short.mp4"]["reason"]
    for name in ("truncated.mp4", "corrupt.mp4", "notes.mp4"):
        assert files[name]["status"] == "skipped", name
        assert name in messages
    assert st.info["manifest"]["counts"] == {"ingested": 1, "skipped": 5}
    assert [v.info["file"] for v in st.videos] == ["good.mp4"]


def test_unreadable_folder_is_skipped(tmp_path, monkeypatch):
    src = tmp_path / "v"
    write_pattern_video(src / "ok" / "a.mp4", seconds=3, fps=30, size=(64, 64))
    locked = src / "locked"
    write_pattern_video(locked / "b.mp4", seconds=3, fps=30, size=(64, 64))
    if os.geteuid() == 0:  # root reads everything: make the OS refuse the listing instead
        real = os.scandir

        def scandir(path="."):
            if os.fspath(path) == os.fspath(locked):
                raise PermissionError(13, "Permission denied", os.fspath(path))
            return real(path)

        monkeypatch.setattr(os, "scandir", scandir)
    else:
        locked.chmod(0)
    try:
        with pytest.warns(UserWarning, match="unreadable folder.*locked"):
            st = ingest_videos(src, tmp_path / "s", image_size=16, filters=NO_FILTERS)
    finally:
        locked.chmod(0o755)
    man = st.info["manifest"]
    assert [u["folder"] for u in man["unreadable_folders"]] == [str(locked)]
    assert [v.info["file"] for v in st.videos] == [os.path.join("ok", "a.mp4")]


def test_missing_folder_and_empty_result_raise(tmp_path):
    with pytest.raises(FileNotFoundError, match="does_not_exist"):
        ingest_videos(tmp_path / "does_not_exist", tmp_path / "s", image_size=16)
    (tmp_path / "none").mkdir()
    with pytest.raises(ValueError, match="no video files"):
        ingest_videos(tmp_path / "none", tmp_path / "s0", image_size=16)
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "x.mp4").write_text("not a video")
    with pytest.warns(UserWarning), pytest.raises(ValueError, match="no frames kept"):
        ingest_videos(tmp_path / "bad", tmp_path / "s1", image_size=16)
    assert json.loads((tmp_path / "s1" / "manifest.json").read_text())["counts"] == {"skipped": 1}


def test_resume_skips_stored_videos_and_keeps_earlier_work(tmp_path):
    src = tmp_path / "v"
    write_pattern_video(src / "a.mp4", seconds=4, fps=30, size=(64, 64), seed=1)
    st = ingest_videos(src, tmp_path / "s", image_size=16)
    shard = tmp_path / "s" / st.videos[0].shard
    mtime = shard.stat().st_mtime_ns
    write_pattern_video(src / "b.mp4", seconds=4, fps=30, size=(64, 64), seed=2)
    shutil.copy(src / "a.mp4", src / "a_copy.mp4")
    (src / "broken.mp4").write_text("garbage")
    with pytest.warns(UserWarning, match="broken.mp4"):
        st2 = ingest_videos(src, tmp_path / "s", image_size=16)
    status = {r["file"]: r["status"] for r in st2.info["manifest"]["files"]}
    assert status == {
        "a.mp4": "resumed",
        "a_copy.mp4": "skipped",
        "b.mp4": "ingested",
        "broken.mp4": "skipped",
    }
    assert shard.stat().st_mtime_ns == mtime  # not decoded or rewritten
    assert len(st2.videos) == 2 and all(st2.has(v.name, v.hash, verify=True) for v in st2.videos)
    assert find_videos(src)[0][0].name == "a.mp4"
    # the store on disk agrees with the returned object
    assert len(FrameStore(tmp_path / "s").videos) == 2
