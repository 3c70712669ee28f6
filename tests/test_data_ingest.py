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
from vlv.data.sources.videofile import Mp4Writer, write_pattern_video
from vlv.data.store import FrameStore, file_sha256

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


def texture(seed: int, size: int = 96) -> np.ndarray:
    """A sharp random-block RGB frame, different for every seed (frame N of a test video is texture N)."""
    small = np.random.default_rng(seed).integers(40, 256, (12, 12, 3), dtype=np.uint8)
    return cv2.resize(small, (size, size), interpolation=cv2.INTER_NEAREST)


def assert_frames_are(st: FrameStore, name: str, indices: np.ndarray, size: int) -> None:
    """The stored frames of `name` show the textures of the source frames `indices`."""
    frames = np.asarray(st.frames(name))[:, 0]
    for f, n in zip(frames, indices, strict=True):
        want = cv2.resize(texture(int(n)), (size, size), interpolation=cv2.INTER_AREA)
        assert np.abs(f.astype(int) - want.astype(int)).mean() < 12, n


@pytest.mark.parametrize("ext", ["mp4", "mkv"])
def test_a_timestamp_gap_is_sampled_by_time_and_splits_the_segment(tmp_path, ext):
    from tests.ffmpeg_videos import encode_frames
    from vlv.data.ingest.cli import summary_table

    # 300 frames at 30 fps whose timestamps jump 3 s at frame 100: frame N is shown at N/30 + 3 [N >= 100]
    src = tmp_path / "v"
    src.mkdir()
    encode_frames(src / f"gap.{ext}", [texture(n) for n in range(300)], setpts="N/30+3*gte(N,100)")
    st = ingest_videos(src, tmp_path / "s", image_size=32, filters=NO_FILTERS, workers=0, progress=False)
    first, second = st.videos
    # one sample every 1.5 s of presentation time; the sample after the hole starts a new segment and the
    # next targets count from it
    np.testing.assert_array_equal(st.meta(first.name)["frame_index"], [0, 45, 90])
    np.testing.assert_array_equal(st.meta(second.name)["frame_index"], [100, 145, 190, 235, 280])
    for v in (first, second):
        idx = st.meta(v.name)["frame_index"]
        shown = idx / 30 + 3 * (idx >= 100)
        np.testing.assert_allclose(st.meta(v.name)["time_s"], shown, atol=1e-3)  # the true times
        np.testing.assert_allclose(np.diff(st.meta(v.name)["time_s"]), 1.5, atol=1 / 30)
        assert_frames_are(st, v.name, idx, 32)  # and the frames shown then
    (rec,) = st.info["manifest"]["files"]
    assert rec["time_gaps"] == 1
    assert [s["start_s"] for s in rec["segments"]] == [0.0, pytest.approx(6.3333, abs=1e-3)]
    assert rec["duration_s"] == pytest.approx(13.0, abs=1e-3) and not rec["truncated"]
    timing = rec["pts_irregularity"]
    assert timing["vfr"] and timing["gaps"] == 1 and timing["repaired"] == 0
    assert timing["median_interval_s"] == pytest.approx(1 / 30, abs=1e-3)
    assert timing["max_deviation_s"] == pytest.approx(3.0, abs=1e-3)
    assert st.info["manifest"]["vfr_files"] == 1 and st.info["manifest"]["time_gaps"] == 1
    assert first.info["pts_irregularity"] == timing  # the index has it too
    assert "VFR: frame intervals up to 3.000 s off the median, 1 gap(s), 1 split(s)" in summary_table(
        st.info["manifest"], 1.0)


def test_jittered_timestamps_are_sampled_every_interval_of_presentation_time(tmp_path):
    from tests.ffmpeg_videos import encode_frames

    # frame N shown at N/30 + 0.01 sin(N): intervals from 24 to 43 ms, no gap
    src = tmp_path / "v"
    src.mkdir()
    encode_frames(src / "jitter.mkv", [texture(n) for n in range(300)], setpts="N/30+0.01*sin(N)")
    st = ingest_videos(src, tmp_path / "s", image_size=32, filters=NO_FILTERS, workers=0, progress=False)
    (v,) = st.videos
    n = np.arange(300)
    shown = n / 30 + 0.01 * np.sin(n)
    d = np.diff(shown)
    idx, t = st.meta(v.name)["frame_index"], st.meta(v.name)["time_s"]
    assert len(idx) == 7
    np.testing.assert_allclose(t, shown[idx], atol=1e-3)  # Matroska rounds to whole milliseconds
    steps = np.diff(t)
    assert np.all(np.abs(steps - 1.5) <= d.max() + 1e-3), steps  # within one frame of 1.5 s
    assert_frames_are(st, v.name, idx, 32)
    timing = st.info["manifest"]["files"][0]["pts_irregularity"]
    dev = d - np.median(d)
    assert timing["vfr"] and timing["gaps"] == 0
    assert timing["max_deviation_s"] == pytest.approx(np.abs(dev).max(), abs=1.5e-3)
    assert timing["std_deviation_s"] == pytest.approx(dev.std(), abs=1e-3)


@pytest.mark.parametrize("rate", ["15", "25", "30000/1001"])
def test_constant_frame_rate_samples_the_frames_counting_did(tmp_path, rate):
    from tests.ffmpeg_videos import ffmpeg

    # 25 fps puts samples halfway between two frames (37.5 frames apart); 30000/1001 and 15 fps in
    # Matroska have timestamps rounded to milliseconds: the frames are those the frame-count sampler
    # chose (round(k * 1.5 * fps), ties to even), at k / fps
    src = tmp_path / "v"
    src.mkdir()
    for ext in ("mp4", "mkv"):
        ffmpeg("-f", "lavfi", "-i", f"testsrc2=size=64x48:rate={rate}", "-t", "20", "-c:v", "libx264",
               "-preset", "ultrafast", "-bf", "3", "-pix_fmt", "yuv420p", str(src / f"cfr.{ext}"))
    st = ingest_videos(src, tmp_path / "s", image_size=16, filters=NO_FILTERS, workers=0, progress=False)
    for rec in st.info["manifest"]["files"]:
        fps, n = rec["fps"], rec["frames_decoded"]
        want = [round(k * 1.5 * fps) for k in range(n) if round(k * 1.5 * fps) < n]
        (seg,) = rec["segments"]
        meta = st.meta(seg["name"])
        np.testing.assert_array_equal(meta["frame_index"], want, err_msg=rec["file"])
        np.testing.assert_allclose(meta["time_s"], np.asarray(want) / fps, atol=1e-5)
        assert rec["duration_s"] == pytest.approx(n / fps) and rec["time_gaps"] == 0
        assert not rec["pts_irregularity"]["vfr"] and rec["pts_irregularity"]["gaps"] == 0


def test_ingested_files_follow_the_umask(tmp_path):
    src = tmp_path / "v"
    write_pattern_video(src / "a.mp4", seconds=4, fps=30, size=(64, 64))
    old = os.umask(0o027)
    try:
        for codec in ("npy", "jpeg"):
            out = tmp_path / codec
            ingest_videos(src, out, image_size=16, codec=codec, workers=0, progress=False)
            written = [p for p in out.rglob("*") if p.is_file()]
            assert {p.name for p in written} >= {"index.json", "manifest.json", ".index.lock"}
            assert {oct(p.stat().st_mode & 0o777) for p in written} == {"0o640"}, codec
    finally:
        os.umask(old)
