"""`python -m vlv.data.ingest`: the issue's acceptance folder, hostile names, options, and the table."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.ffmpeg_videos import acceptance_folder, ffmpeg, h264_with_bframes_and_audio, vp9
from vlv.data.ingest import ingest_videos
from vlv.data.ingest.cli import cli_config
from vlv.data.store import FrameStore

REPO = Path(__file__).resolve().parents[1]


def run_cli(*args: str | bytes) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "vlv.data.ingest", *args], capture_output=True, text=True,
                          env=env, timeout=300, cwd=REPO)


def test_acceptance_folder_keeps_120_and_40_frames_and_skips_the_broken(tmp_path):
    src = acceptance_folder(tmp_path / "videos")  # the sizes: 180 s H.264 and 60 s VP9
    r = run_cli(str(src), str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    man = json.loads((tmp_path / "out" / "manifest.json").read_text())
    files = {f["file"]: f for f in man["files"]}
    assert files["tour_h264.mp4"]["status"] == "ingested" and files["tour_h264.mp4"]["kept"] == 120
    assert files["tour_vp9.webm"]["status"] == "ingested" and files["tour_vp9.webm"]["kept"] == 40
    assert files["tour_h264.mp4"]["duration_s"] == pytest.approx(180, abs=0.1)
    assert "empty" in files["empty.mp4"]["reason"]
    for bad in ("tour_h264_truncated.mp4", "notes.mp4"):
        assert files[bad]["status"] == "skipped" and "cannot be opened" in files[bad]["reason"], bad
    assert man["counts"] == {"ingested": 2, "skipped": 3}
    # the summary table names every file and the totals
    for name in files:
        assert name in r.stdout
    assert "160 frames kept" in r.stdout
    st = FrameStore(tmp_path / "out")
    assert st.total_frames == 160 and st.image_size == 64
    times = st.meta(st.videos[0].name)["time_s"]
    np.testing.assert_allclose(np.diff(times), 1.5, atol=1e-4)


def test_non_utf8_name_is_ingested_through_a_safe_path_and_options_apply(tmp_path):
    src = tmp_path / "v"
    src.mkdir()
    vp9(src / "a.webm", 6)
    raw = os.fsencode(src) + b"/tour\xff.mkv"
    vp9(Path(os.fsdecode(raw)), 4.5, size="96x96")  # different content: not a duplicate
    r = run_cli(str(src), str(tmp_path / "out"), "image_size=32", "codec=jpeg", "sample_every_s=0.75",
                "filters.duplicate_threshold=0")
    assert r.returncode == 0, r.stderr
    st = FrameStore(tmp_path / "out")
    files = {f["file"]: f for f in st.info["manifest"]["files"]}
    assert files["tour\\xff.mkv"]["status"] == "ingested" and files["tour\\xff.mkv"]["kept"] == 6
    assert files["a.webm"]["kept"] == 8 and st.codec == "jpeg" and st.image_size == 32
    (seg,) = files["tour\\xff.mkv"]["segments"]  # nothing dropped: one segment of all 6 frames
    assert seg["frames"] == 6 and st.frames(seg["name"])[5].shape == (1, 32, 32, 3)


def test_symlinked_folders_are_followed_once_and_recorded(tmp_path):
    src = tmp_path / "v"
    (src / "real").mkdir(parents=True)
    vp9(src / "real" / "a.webm", 4.5)
    other = tmp_path / "elsewhere"
    other.mkdir()
    vp9(other / "b.webm", 4.5, size="96x96")
    os.symlink(other, src / "linked")
    os.symlink(src, src / "real" / "loop")  # a cycle back to the root
    st = ingest_videos(src, tmp_path / "out", image_size=16, workers=0, progress=False)
    links = {d["folder"]: d for d in st.info["manifest"]["symlinked_folders"]}
    assert links[os.path.join("linked")]["followed"] and not links[os.path.join("real", "loop")]["followed"]
    assert sorted(v.info["file"] for v in st.videos) == [os.path.join("linked", "b.webm"),
                                                          os.path.join("real", "a.webm")]


def test_cli_rejects_unknown_options_and_reports_failure(tmp_path):
    with pytest.raises(SystemExit, match="unknown option"):
        cli_config(["no_such_option=1"])
    assert cli_config(["filters.blur_threshold=0"])["filters"]["blur_threshold"] == 0
    (tmp_path / "v").mkdir()
    shutil.copy(__file__, tmp_path / "v" / "x.mp4")
    r = run_cli(str(tmp_path / "v"), str(tmp_path / "out"))
    assert r.returncode == 1 and "no frames kept" in r.stderr and "x.mp4" in r.stdout


def test_an_experiment_points_at_an_ingested_store(tmp_path, tiny_cfg):
    from vlv.pipeline.stages import Pipeline

    size = int(tiny_cfg().scale.image_size)
    src = tmp_path / "v"
    src.mkdir()
    vp9(src / "a.webm", 6)
    ingest_videos(src, tmp_path / "store", image_size=size, codec="jpeg", progress=False)
    cfg = tiny_cfg("dataset=yt", f"+dataset.store_dir={tmp_path / 'store'}")
    data = Pipeline(cfg, tmp_path / "run").get("data")
    st = FrameStore(data)
    assert [v.name for v in st.videos] == [v.name for v in FrameStore(tmp_path / "store").videos]
    assert st.codec == "jpeg" and np.asarray(st.frames(st.videos[0].name)).shape == (4, 1, size, size, 3)
    # a moved store is the same input; a store with another video is a new one
    shutil.copytree(tmp_path / "store", tmp_path / "moved")
    moved = Pipeline(tiny_cfg("dataset=yt", f"+dataset.store_dir={tmp_path / 'moved'}"), tmp_path / "run")
    assert moved.get("data") == data
    vp9(src / "b.webm", 4.5, size="96x96")
    ingest_videos(src, tmp_path / "moved", image_size=size, codec="jpeg", progress=False)
    again = Pipeline(tiny_cfg("dataset=yt", f"+dataset.store_dir={tmp_path / 'moved'}"), tmp_path / "run")
    assert again.get("data") != data and len(FrameStore(again.get("data"))) == 2
    with pytest.raises(ValueError, match="image_size"):
        Pipeline(tiny_cfg("dataset=yt", f"+dataset.store_dir={tmp_path / 'store'}", "scale.image_size=8"),
                 tmp_path / "run").get("data")


def test_hostile_entries_are_manifest_lines(tmp_path):
    src = tmp_path / "v"
    src.mkdir()
    vp9(src / "good.webm", 4.5)
    os.mkfifo(src / "pipe.mp4")  # reading it would block forever
    os.symlink(src / "nowhere.mp4", src / "dangling.mp4")
    shutil.copy(src / "good.webm", src / "line\nbreak.webm")  # same bytes: a duplicate, opened safely
    (src / "folder.mp4").mkdir()
    st = ingest_videos(src, tmp_path / "out", image_size=16, progress=False)
    files = {f["file"]: f for f in st.info["manifest"]["files"]}
    assert set(files) == {"good.webm", "pipe.mp4", "dangling.mp4", "line\nbreak.webm"}
    assert files["good.webm"]["status"] == "ingested"
    assert files["pipe.mp4"]["reason"] == "not a regular file"
    assert files["dangling.mp4"]["reason"].startswith("unreadable")
    odd = files["line\nbreak.webm"]  # decoded through the safe path, then found to be a copy
    assert odd["status"] == "skipped" and "duplicate" in odd["reason"]
    assert odd["kept"] == files["good.webm"]["kept"]


def test_truncated_streamable_file_keeps_what_decodes_and_says_so(tmp_path):
    src = tmp_path / "v"
    src.mkdir()
    h264_with_bframes_and_audio(tmp_path / "full.mp4", 30)
    ffmpeg("-i", str(tmp_path / "full.mp4"), "-c", "copy", "-movflags", "+faststart",
           str(tmp_path / "fast.mp4"))
    data = (tmp_path / "fast.mp4").read_bytes()
    (src / "cut.mp4").write_bytes(data[: len(data) // 2])  # index first: the front half still plays
    r = run_cli(str(src), str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    (rec,) = json.loads((tmp_path / "out" / "manifest.json").read_text())["files"]
    assert rec["status"] == "ingested" and rec["truncated"] and 5 <= rec["kept"] < 20
    assert rec["declared_frames"] == 900 and rec["frames_decoded"] < 900 and "truncated?" in r.stdout


def snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every path under `root` (itself included) with its size and mtime."""
    return {str(p): (p.stat().st_size, p.stat().st_mtime_ns) for p in [root, *root.rglob("*")]}


def test_out_dir_that_is_a_file_is_one_clear_error_and_nothing_is_written(tmp_path, capsys):
    from vlv.data.ingest.cli import main

    src = tmp_path / "v"
    src.mkdir()
    vp9(src / "a.webm", 4.5)
    out = tmp_path / "out.txt"
    out.write_text("a file where the store should go\n")
    before = snapshot(tmp_path)
    assert main([str(src), str(out)]) == 1
    err = capsys.readouterr()
    assert err.err.strip() == f"error: OUT_DIR {out} is a file, not a folder; nothing was written"
    assert err.out == ""
    assert main([str(src), str(out / "store")]) == 1
    assert f"OUT_DIR {out / 'store'} lies under {out}, which is a file" in capsys.readouterr().err
    assert snapshot(tmp_path) == before
    with pytest.raises(NotADirectoryError, match="OUT_DIR .*out.txt is a file"):
        ingest_videos(src, out, image_size=16, progress=False)


def test_reingest_at_another_image_size_is_refused_before_anything_is_written(tmp_path, capsys):
    from vlv.data.ingest.cli import main

    src = tmp_path / "v"
    src.mkdir()
    vp9(src / "a.webm", 4.5)
    ingest_videos(src, tmp_path / "out", image_size=32, workers=0, progress=False)
    vp9(src / "b.webm", 4.5, size="96x96")  # something new to ingest: the refusal is not "nothing to do"
    capsys.readouterr()
    before = snapshot(tmp_path / "out")
    assert main([str(src), str(tmp_path / "out"), "image_size=64"]) == 1
    res = capsys.readouterr()
    assert res.out == ""  # no table of the earlier run's manifest, no "ingested N"
    assert res.err.strip() == (
        f"error: OUT_DIR {tmp_path / 'out'} holds a store with image_size=32, this run asks for "
        "image_size=64; nothing was written: ingest into another OUT_DIR, or pass image_size=32 to add "
        "to this store")
    assert main([str(src), str(tmp_path / "out"), "image_size=32", "codec=jpeg"]) == 1
    assert "codec=npy, this run asks for codec=jpeg" in capsys.readouterr().err
    assert snapshot(tmp_path / "out") == before
    assert main([str(src), str(tmp_path / "out"), "image_size=32"]) == 0  # the store's size: it adds b
    res = capsys.readouterr()
    assert "ingested 1, resumed 1" in res.out and len(FrameStore(tmp_path / "out").videos) == 2


def test_help_names_the_override_an_experiment_needs(capsys):
    from vlv.data.ingest.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    assert "+dataset.store_dir=OUT_DIR" in text and "VIDEO_DIR OUT_DIR" in text
    assert " dataset.store_dir" not in text.replace("\n", " ")
