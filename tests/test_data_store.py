"""The frame store: round trips, hashes, clear errors, and atomic writes under a simulated crash."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vlv.data.store import FrameStore
from vlv.fileio import config_hash


def _frames(t: int, v: int = 1, s: int = 8, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, size=(t, v, s, s, 3), dtype=np.uint8)


def test_round_trip(tmp_path):
    st = FrameStore.create(tmp_path / "s", source="syn", image_size=8, views=4)
    f = _frames(5, 4)
    meta = {"action": np.array([0, 1, 2, 0], np.int8), "pose": np.zeros((5, 3), np.float32)}
    st.write_video("h1_t0000", f, meta, {"house": 1}, content_hash="abc")
    again = FrameStore(tmp_path / "s")
    assert [v.name for v in again.videos] == ["h1_t0000"]
    v = again.videos[0]
    assert (v.length, v.views, v.hash, v.info) == (5, 4, "abc", {"house": 1})
    got = again.frames("h1_t0000")
    assert isinstance(got, np.memmap) and got.dtype == np.uint8 and got.shape == (5, 4, 8, 8, 3)
    np.testing.assert_array_equal(got, f)
    m = again.meta("h1_t0000")
    np.testing.assert_array_equal(m["action"], meta["action"])
    assert set(again.meta("h1_t0000", ["pose"])) == {"pose"}
    assert again.has("h1_t0000") and again.has("h1_t0000", "abc", verify=True)
    assert not again.has("h1_t0000", "other") and not again.has("missing")
    index = json.loads((tmp_path / "s" / "index.json").read_text())
    assert (
        index["format"] == 1
        and index["source"] == "syn"
        and index["videos"][0]["shard"].endswith(".frames.npy")
    )


def test_verify_detects_changed_frames(tmp_path):
    st = FrameStore.create(tmp_path, source="interaction", image_size=8, views=1)
    st.write_video("a", _frames(3))
    path = tmp_path / st.videos[0].shard
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF
    path.write_bytes(bytes(data))
    assert FrameStore(tmp_path).has("a") and not FrameStore(tmp_path).has("a", verify=True)


def test_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="index.json"):
        FrameStore(tmp_path / "nothing")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "index.json").write_text("{not json")
    with pytest.raises(ValueError, match="corrupt"):
        FrameStore(tmp_path / "bad")
    (tmp_path / "bad" / "index.json").write_text(json.dumps({"format": 1, "source": "x"}))
    with pytest.raises(ValueError, match="image_size"):
        FrameStore(tmp_path / "bad")
    st = FrameStore.create(tmp_path / "s", source="syn", image_size=8, views=4)
    with pytest.raises(ValueError, match="views=4"):
        FrameStore.create(tmp_path / "s", source="syn", image_size=8, views=1)
    with pytest.raises(ValueError, match="'v'.*shape"):
        st.write_video("v", _frames(3, 1))
    with pytest.raises(ValueError, match="uint8"):
        st.write_video("v", _frames(3, 4).astype(np.float32))
    with pytest.raises(ValueError, match="meta\\['action'\\]"):
        st.write_video("v", _frames(3, 4), {"action": np.zeros(3, np.int8)})
    with pytest.raises(ValueError, match="invalid video name"):
        st.write_video("../evil", _frames(3, 4))
    with pytest.raises(KeyError, match="nope"):
        st.frames("nope")


def test_crash_mid_write_leaves_no_complete_looking_video(tmp_path):
    st = FrameStore.create(tmp_path, source="syn", image_size=8, views=1)
    st.write_video("good", _frames(4, seed=1), content_hash="g")
    bad_meta = {"action": np.zeros(9, np.int8)}  # found wrong after the frames have been streamed to disk
    with pytest.raises(ValueError, match="meta"):
        st.write_video("new", _frames(6, seed=2), bad_meta, content_hash="n")
    with pytest.raises(ValueError, match="meta"):  # overwriting an existing video fails the same way
        st.write_video("good", _frames(6, seed=3), bad_meta, content_hash="g2")
    reopened = FrameStore(tmp_path)
    assert [v.name for v in reopened.videos] == []  # "good" was un-listed before its files were replaced
    assert not reopened.has("new") and not (tmp_path / "videos" / "new.frames.npy").exists()
    assert not list((tmp_path / "videos").glob(".*"))
    # the old files of "good" are intact, and a resumed write completes
    np.testing.assert_array_equal(np.load(tmp_path / "videos" / "good.frames.npy"), _frames(4, seed=1))
    reopened.write_video("new", _frames(6, seed=2), content_hash="n")
    assert FrameStore(tmp_path).has("new", "n", verify=True)


def test_uncommitted_batch_is_invisible_until_commit(tmp_path):
    st = FrameStore.create(tmp_path, source="syn", image_size=8, views=1)
    st.write_video("a", _frames(2), commit=False)
    assert len(FrameStore(tmp_path)) == 0
    st.write_video("b", _frames(2), commit=False)
    st.commit()
    st.sort_videos()
    assert [v.name for v in FrameStore(tmp_path).videos] == ["a", "b"]


def test_config_hash_is_canonical():
    assert config_hash({"a": 1, "b": [1, 2]}) == config_hash({"b": [1, 2], "a": 1})
    assert config_hash({"a": 1}) != config_hash({"a": 2})
