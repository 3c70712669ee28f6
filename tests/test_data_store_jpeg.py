"""The jpeg frame store: round trip, numpy-style indexing, tar layout, verification, tampering,
datasets over it, and bounded open files under a lowered RLIMIT_NOFILE."""

from __future__ import annotations

import json
import subprocess
import sys
import tarfile
import textwrap
from pathlib import Path

import cv2
import numpy as np
import pytest

from vlv.data.datasets import PairDataset, QuadrupleDataset, TrajectoryDataset
from vlv.data.store import FrameStore

REPO = Path(__file__).resolve().parents[1]


def smooth_frames(t: int, views: int, size: int, seed: int = 0) -> np.ndarray:
    """Frames of upscaled random blocks: textured like a scene, smooth enough for JPEG to keep."""
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (t, views, 6, 6, 3), dtype=np.uint8)
    return np.stack([[cv2.resize(small[i, v], (size, size), interpolation=cv2.INTER_CUBIC)
                      for v in range(views)] for i in range(t)])


@pytest.fixture
def jpeg_store(tmp_path):
    st = FrameStore.create(tmp_path / "j", source="syn", image_size=32, views=4, codec="jpeg", quality=95)
    frames = smooth_frames(7, 4, 32)
    st.write_video("tour_a", frames, {"action": np.arange(6, dtype=np.int8) % 3})
    st.write_video("tour_b", smooth_frames(5, 4, 32, seed=1), {"action": np.zeros(4, np.int8)})
    return FrameStore(tmp_path / "j"), frames


def test_round_trip_and_indexing_match_numpy(jpeg_store):
    st, frames = jpeg_store
    f = st.frames("tour_a")
    full = np.asarray(f)
    assert full.shape == frames.shape == f.shape and full.dtype == np.uint8
    assert np.abs(full.astype(int) - frames).mean() < 6.0  # lossy, but close (chroma is subsampled)
    for key in (3, (3, 2), (slice(1, 4),), (slice(None), 0), (slice(2, None, 2), slice(1, 3)), -1, (2, -1),
                (slice(None), 1, slice(0, 4)), ([0, 5],)):
        got = f[key]
        np.testing.assert_array_equal(np.asarray(got), full[key], err_msg=str(key))
    np.testing.assert_array_equal(np.asarray(f[:, 0][2:5]), full[2:5, 0])
    assert f[:, 0].shape == (7, 32, 32, 3) and len(f[1:3]) == 2
    with pytest.raises(IndexError):
        f[7]


def test_shards_are_tars_with_a_matching_offsets_table(jpeg_store):
    st, _ = jpeg_store
    v = st.video("tour_a")
    shard = st.root / v.shard
    offsets = np.load(str(shard) + ".idx.npy")
    with tarfile.open(shard) as tar:
        members = tar.getmembers()
        assert [m.name for m in members[:5]] == ["tour_a/000000.v0.jpg", "tour_a/000000.v1.jpg",
                                                 "tour_a/000000.v2.jpg", "tour_a/000000.v3.jpg",
                                                 "tour_a/000001.v0.jpg"]
        assert [(m.offset_data, m.size) for m in members] == [tuple(o) for o in offsets.reshape(-1, 2)]
        one = cv2.imdecode(np.frombuffer(tar.extractfile(members[6]).read(), np.uint8), cv2.IMREAD_COLOR)
    np.testing.assert_array_equal(cv2.cvtColor(one, cv2.COLOR_BGR2RGB), st.frames("tour_a")[1, 2])
    assert json.loads((st.root / "index.json").read_text())["codec"] == "jpeg"


def test_verify_detects_damage_and_codec_mismatch_is_refused(jpeg_store, tmp_path):
    st, _ = jpeg_store
    v = st.video("tour_b")
    assert st.has("tour_b", v.hash, verify=True)
    shard = st.root / v.shard
    data = bytearray(shard.read_bytes())
    data[700] ^= 0xFF
    shard.write_bytes(bytes(data))
    assert st.has("tour_b") and not st.has("tour_b", verify=True)
    shard.write_bytes(bytes(data[: len(data) // 2]))
    assert not st.has("tour_b")
    with pytest.raises(ValueError, match="codec='jpeg'"):
        FrameStore.create(st.root, source="syn", image_size=32, views=4, codec="npy")
    assert FrameStore.create(st.root, source="syn", image_size=32, views=4).codec == "jpeg"  # None keeps it


@pytest.mark.parametrize("field,value", [("name", "../../outside"), ("shard", "../../outside.tar"),
                                         ("meta", "/etc/passwd"), ("shard", "videos/tour_b.frames.npy")])
def test_tampered_index_cannot_point_outside_the_store(jpeg_store, field, value):
    st, _ = jpeg_store
    index = json.loads((st.root / "index.json").read_text())
    index["videos"][0][field] = value
    (st.root / "index.json").write_text(json.dumps(index))
    with pytest.raises(ValueError, match="corrupt frame store index"):
        FrameStore(st.root)


def test_datasets_over_jpeg_equal_datasets_over_the_decoded_raw_store(jpeg_store, tmp_path):
    st, _ = jpeg_store
    raw = FrameStore.create(tmp_path / "raw", source="syn", image_size=32, views=4)
    labels = tmp_path / "labels"
    labels.mkdir()
    for v in st.videos:
        raw.write_video(v.name, np.asarray(st.frames(v.name)), st.meta(v.name))
        np.savez(labels / f"{v.name}.npz", action=np.ones(v.length - 1, np.int64),
                 action_conf=np.full(v.length - 1, 0.5, np.float32), reward=np.eye(5, dtype=np.float32)[
                     np.arange(v.length) % 5])
    for a, b in ((PairDataset(st, view=2), PairDataset(raw, view=2)),
                 (QuadrupleDataset(st, labels, "pano"), QuadrupleDataset(raw, labels, "pano"))):
        assert len(a) == len(b) == 10
        for i in (0, 5, 9):
            for k in a[i]:
                np.testing.assert_array_equal(a[i][k].numpy(), b[i][k].numpy())
    ta, tb = TrajectoryDataset(st, view=None)[1], TrajectoryDataset(raw, view=None)[1]
    np.testing.assert_array_equal(ta["frames"].numpy(), tb["frames"].numpy())


@pytest.mark.parametrize("codec", ["npy", "jpeg"])
def test_more_videos_than_the_open_file_limit(tmp_path, codec):
    n_videos = 120
    st = FrameStore.create(tmp_path / "s", source="syn", image_size=8, views=1, codec=codec)
    for k in range(n_videos):
        st.write_video(f"v{k:03d}", np.full((3, 1, 8, 8, 3), k, np.uint8), commit=False)
    st.commit()
    script = textwrap.dedent(f"""
        import resource, sys
        import numpy as np
        from vlv.data.datasets import PairDataset
        resource.setrlimit(resource.RLIMIT_NOFILE, (64, 64))
        ds = PairDataset(sys.argv[1])
        for _ in range(2):
            for i in range(len(ds)):
                item = ds[i]
                assert int(item["obs"][0, 0, 0]) in range({n_videos})
        assert ds.reader.open_videos <= ds.reader.max_open
        print("ok", ds.reader.open_videos)
    """)

    def walk(max_open: int) -> subprocess.CompletedProcess[str]:
        env = {"PYTHONPATH": str(REPO / "src"), "VLV_MAX_OPEN_VIDEOS": str(max_open), "PATH": "/usr/bin:/bin"}
        return subprocess.run([sys.executable, "-c", script, str(tmp_path / "s")], capture_output=True,
                              text=True, env=env, timeout=120)

    r = walk(32)
    assert r.returncode == 0 and r.stdout.startswith("ok 32"), r.stderr
    unbounded = walk(10**6)  # the same walk holding every video open runs out of descriptors
    assert unbounded.returncode != 0 and "Too many open files" in unbounded.stderr


@pytest.mark.parametrize("codec", ["npy", "jpeg"])
def test_writer_streams_frames_to_disk_and_matches_write_video(tmp_path, codec):
    from vlv.data.store import VideoFileWriter

    frames = smooth_frames(40, 1, 64, seed=3)
    st = FrameStore.create(tmp_path / "s", source="yt", image_size=64, views=1, codec=codec)
    w = VideoFileWriter(st.root, "long", views=1, image_size=64, codec=codec)
    sizes = []
    for f in frames:
        w.append(f)
        w._f.flush()
        sizes.append(w.tmp.stat().st_size)
    assert sizes[-1] > sizes[len(sizes) // 2] > sizes[0] > 0  # on disk as it goes, not held until the end
    st.add(w.finish({"time_s": np.arange(40, dtype=np.float32)}, {"file": "x"}))
    st.write_video("whole", frames, {"time_s": np.arange(40, dtype=np.float32)})
    np.testing.assert_array_equal(np.asarray(st.frames("long")), np.asarray(st.frames("whole")))
    if codec == "npy":
        assert st.video("long").frames_sha256 == st.video("whole").frames_sha256
        np.testing.assert_array_equal(np.load(st.root / st.video("long").shard), frames)
    assert not w.tmp.exists()
