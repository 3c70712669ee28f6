"""Ingested videos become contiguous segments: no pair, quadruple or label spans a dropped frame.

The videos are written here, one still texture per second at 10 fps and one sample a second, so which
samples the filters drop is known exactly: a dark second is dropped and ends a segment, a second that
repeats the one before is dropped as a duplicate and does not.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from vlv.data.datasets import PairDataset, QuadrupleDataset
from vlv.data.ingest import ingest_videos, segment_name, video_name
from vlv.data.sources.videofile import Mp4Writer
from vlv.data.store import FrameStore, file_sha256

FPS, SIZE = 10, 32


def texture(seed: int) -> np.ndarray:
    """A sharp, bright 96 x 96 RGB frame, different for every seed."""
    small = np.random.default_rng(seed).integers(40, 256, (12, 12, 3), dtype=np.uint8)
    return cv2.resize(small, (96, 96), interpolation=cv2.INTER_NEAREST)


def write_seconds(path: Path, seconds: list[str]) -> Path:
    """One second per entry: "dark", "same" (the previous second again) or a texture seed."""
    last = texture(0)
    with Mp4Writer(path, FPS, (96, 96)) as w:
        for kind in seconds:
            img = last // 20 if kind == "dark" else last if kind == "same" else texture(int(kind))
            if kind != "dark":
                last = img
            for _ in range(FPS):
                w.write(img)
    return path


# samples 0..8: A, dark, B, B again, C, D, dark, E, F
# -> A alone between its neighbours' gaps (isolated, not stored); [B, C, D] (the repeat dropped, no gap);
#    [E, F]
TOUR = ["1", "dark", "2", "same", "3", "4", "dark", "5", "6"]


def test_a_dropped_frame_splits_the_video_and_no_pair_spans_it(tmp_path):
    src = tmp_path / "v"
    write_seconds(src / "tour.mp4", TOUR)
    st = ingest_videos(src, tmp_path / "s", image_size=SIZE, sample_every_s=1.0, workers=0, progress=False)
    base = video_name("tour.mp4", file_sha256(src / "tour.mp4"))
    names = [segment_name(base, 0), segment_name(base, 1)]
    assert [v.name for v in st.videos] == names == [f"{base}-s000", f"{base}-s001"]
    assert [v.length for v in st.videos] == [3, 2]
    np.testing.assert_allclose(st.meta(names[0])["time_s"], [2, 4, 5], atol=1e-6)
    np.testing.assert_allclose(st.meta(names[1])["time_s"], [7, 8], atol=1e-6)
    np.testing.assert_array_equal(st.meta(names[1])["frame_index"], [70, 80])
    v0 = st.video(names[0])
    assert v0.info["segment"] == 0 and v0.info["segments"] == 2 and v0.info["start_s"] == 2.0

    (rec,) = json.loads((tmp_path / "s" / "manifest.json").read_text())["files"]
    assert rec["status"] == "ingested" and rec["sampled"] == 9 and rec["kept"] == 6
    assert rec["dropped"] == {"dark": 2, "blur": 0, "duplicate": 1, "person": 0, "outdoor": 0}
    assert rec["frames_stored"] == 5 and rec["isolated"] == 1
    assert rec["segments"] == [{"name": names[0], "frames": 3, "start_s": 2.0},
                               {"name": names[1], "frames": 2, "start_s": 7.0}]
    man = st.info["manifest"]
    assert (man["frames_kept"], man["frames_stored"], man["segments"], man["isolated"]) == (6, 5, 2, 1)

    pairs = PairDataset(st)
    assert len(pairs) == (3 - 1) + (2 - 1) == 3
    # each pair's frames are the two textures a second (or a dropped repeat) apart
    want = [(2, 3), (3, 4), (5, 6)]
    for item, (a, b) in zip((pairs[i] for i in range(3)), want, strict=True):
        for key, seed in (("obs", a), ("next_obs", b)):
            expect = cv2.resize(texture(seed), (SIZE, SIZE), interpolation=cv2.INTER_AREA)
            diff = np.abs(item[key].numpy().transpose(1, 2, 0).astype(int) - expect.astype(int)).mean()
            assert diff < 12, (key, seed, diff)


def test_resume_reuses_every_segment_and_replaces_an_earlier_layout(tmp_path):
    src = tmp_path / "v"
    write_seconds(src / "tour.mp4", TOUR)
    base = video_name("tour.mp4", file_sha256(src / "tour.mp4"))
    old = FrameStore.create(tmp_path / "s", source="yt", image_size=SIZE, views=1)
    old.write_video(base, np.zeros((6, 1, SIZE, SIZE, 3), np.uint8), {}, {"file": "tour.mp4"},
                    content_hash="earlier-layout")  # the file as one video spanning its gaps
    st = ingest_videos(src, tmp_path / "s", image_size=SIZE, sample_every_s=1.0, workers=0, progress=False)
    assert [v.length for v in st.videos] == [3, 2] and base not in st
    assert not (tmp_path / "s" / "videos" / f"{base}.frames.npy").exists()
    again = ingest_videos(src, tmp_path / "s", image_size=SIZE, sample_every_s=1.0, workers=0, progress=False)
    (rec,) = again.info["manifest"]["files"]
    assert rec["status"] == "resumed" and [s["frames"] for s in rec["segments"]] == [3, 2]
    assert rec["isolated"] == 1 and rec["frames_stored"] == 5
    assert [(v.name, v.frames_sha256) for v in again.videos] == [(v.name, v.frames_sha256) for v in st.videos]


def test_segments_a_killed_worker_finished_are_removed_on_the_next_run(tmp_path):
    src = tmp_path / "v"
    write_seconds(src / "tour.mp4", TOUR)
    out = tmp_path / "s"
    FrameStore.create(out, source="yt", image_size=SIZE, views=1)
    orphan = [out / "videos" / "tour.mp4-0123456789-s004.frames.npy", out / "videos" / "x-s001.meta.npz"]
    for p in orphan:
        p.write_bytes(b"left by a crashed worker")
    (out / "videos" / "notes-s1.txt").write_text("not a segment file")
    st = ingest_videos(src, out, image_size=SIZE, sample_every_s=1.0, workers=0, progress=False)
    assert not any(p.exists() for p in orphan) and (out / "videos" / "notes-s1.txt").exists()
    listed = {f"{v.name}.{ext}" for v in st.videos for ext in ("frames.npy", "meta.npz")}
    assert {p.name for p in (out / "videos").iterdir()} == listed | {"notes-s1.txt"}


def test_parts_enter_each_files_segments(tmp_path):
    src = tmp_path / "v"
    write_seconds(src / "a.mp4", TOUR)
    write_seconds(src / "b.mp4", ["7", "8", "dark", "9", "10", "11"])
    for part in (0, 1):
        ingest_videos(src, tmp_path / "s", image_size=SIZE, sample_every_s=1.0, workers=0, part=part,
                      parts=2, progress=False)
    st = FrameStore(tmp_path / "s")
    assert sorted((v.info["file"], v.info["segment"], v.length) for v in st.videos) == [
        ("a.mp4", 0, 3), ("a.mp4", 1, 2), ("b.mp4", 0, 2), ("b.mp4", 1, 3)]
    man = st.info["manifest"]
    assert man["frames_stored"] == 10 and man["segments"] == 4 and man["parts"]["done"] == [0, 1]


def test_a_file_of_isolated_frames_is_skipped(tmp_path):
    src = tmp_path / "v"
    write_seconds(src / "flicker.mp4", ["1", "dark", "2", "dark", "3", "dark"])
    with (pytest.warns(UserWarning, match="only 0 of the 3 kept frames lie in runs of >= 2"),
          pytest.raises(ValueError, match="no frames kept")):
        ingest_videos(src, tmp_path / "s", image_size=SIZE, sample_every_s=1.0, workers=0, progress=False)
    assert not list((tmp_path / "s" / "videos").glob("*.npy"))  # the written runs were removed


def _save_inverse(path: Path) -> Path:
    """An untrained psi saved as train_inverse saves one (labels only need its shapes here)."""
    import pytorch_lightning as pl

    from vlv.labels.inverse import InverseModel

    torch.manual_seed(0)
    m = InverseModel(trunk_layers=2, width=8, conv_channels=16, fc_hidden=16, pool=2)
    torch.save({"state_dict": m.state_dict(), "hyper_parameters": dict(m.hparams),
                "pytorch-lightning_version": pl.__version__}, path)
    return path


def test_pseudo_labels_and_quadruples_count_only_transitions_inside_segments(tmp_path):
    from vlv.labels.detector import Detector, DetectorModule
    from vlv.labels.pseudo import pseudo_label

    src = tmp_path / "v"
    write_seconds(src / "tour.mp4", TOUR)
    st = ingest_videos(src, tmp_path / "s", image_size=SIZE, sample_every_s=1.0, workers=0, progress=False)
    torch.manual_seed(0)
    det = Detector(DetectorModule(width=8, depth=2))
    out = pseudo_label(st, _save_inverse(tmp_path / "psi.ckpt"), "detector", det, tmp_path / "labels",
                       progress=False)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["videos"] == 2 and summary["frames"] == 5 and summary["pairs"] == 3  # not 6 - 1 = 5
    for v in st.videos:
        with np.load(out / f"{v.name}.npz") as z:
            assert z["action"].shape == (v.length - 1,) and z["reward"].shape == (v.length, 5)
    quads = QuadrupleDataset(st, out)
    assert len(quads) == 3
    assert {tuple(quads.index.locate(i)) for i in range(3)} == {(0, 0), (0, 1), (1, 0)}
