"""build_dataset and the conf/dataset/*.yaml files: every key is understood, sizes come from `scale`."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from tests.conftest import compose_cfg
from vlv.data.build import KEYS, build_dataset, check_fresh_samples, dataset_config
from vlv.data.sources.videofile import write_pattern_video
from vlv.data.sources.videographer import room_order
from vlv.data.store import FrameStore
from vlv.sim.splits import make_split, split_seeds


@pytest.mark.parametrize("name", sorted(KEYS))
def test_dataset_configs_compose_and_use_known_keys(name):
    cfg = compose_cfg([f"dataset={name}", "scale=tiny"])
    ds = OmegaConf.to_container(cfg.dataset, resolve=True)
    assert ds["name"] == name and set(ds) <= KEYS[name]
    if name == "syn":
        assert ds["n_houses"] == cfg.scale.houses.video and ds["tours_per_house"] == cfg.scale.tours_per_house
        assert ds["noise_prob"] == 0.2
    if name == "interaction":
        assert ds["n_frames"] == cfg.scale.interaction_frames and ds["n_houses"] == cfg.scale.houses.train


def test_dataset_config_of_an_auxiliary_source():
    scale = compose_cfg(["scale=tiny"]).scale
    wt = dataset_config("walkthrough", scale)
    assert wt["videos"] == scale.walkthrough.videos and wt["seconds"] == scale.walkthrough.seconds
    assert set(wt) <= KEYS["walkthrough"] and wt["render_every"] == 45
    with pytest.raises(FileNotFoundError, match="nosuch"):
        dataset_config("nosuch", scale)


def test_no_video_noise_ablation_sets_noise_to_zero():
    cfg = compose_cfg(["dataset=syn", "scale=tiny", "ablation=no_video_noise"])
    assert cfg.dataset.noise_prob == 0.0


def test_build_syn_on_generated_houses(tmp_path):
    cfg = compose_cfg(
        [
            "dataset=syn",
            "scale=tiny",
            "dataset.n_houses=1",
            "dataset.tours_per_house=2",
            "dataset.workers=1",
            "scale.image_size=24",
        ]
    )
    st = build_dataset(cfg.dataset, cfg.scale, cfg.sim, tmp_path / "syn")
    assert isinstance(st, FrameStore) and len(st.videos) == 2 and st.image_size == 24
    assert {v.info["house"] for v in st.videos} == {split_seeds(0, "video")[0]}
    assert all(v.length >= 2 for v in st.videos)


@pytest.mark.parametrize("name", ["syn", "interaction"])
def test_codec_jpeg_builds_a_compressed_store_close_to_the_raw_one(tmp_path, name):
    over = [f"dataset={name}", "scale=tiny", "dataset.n_houses=1", "dataset.workers=1", "scale.image_size=64",
            "dataset.tours_per_house=1" if name == "syn" else "dataset.n_frames=30"]
    plain = compose_cfg(over)
    raw = build_dataset(plain.dataset, plain.scale, plain.sim, tmp_path / "raw")
    cfg = compose_cfg([*over, "+dataset.codec=jpeg", "+dataset.quality=95"])
    jpg = build_dataset(cfg.dataset, cfg.scale, cfg.sim, tmp_path / "jpg")
    assert raw.codec == "npy" and jpg.codec == "jpeg" and jpg.quality == 95
    assert [v.hash for v in jpg.videos] == [v.hash for v in raw.videos]  # same videos, another encoding
    for v in raw.videos:
        a, b = np.asarray(raw.frames(v.name)).astype(int), np.asarray(jpg.frames(v.name)).astype(int)
        assert a.shape == b.shape and np.abs(a - b).mean() < 4.0
    assert sum(f.stat().st_size for f in (tmp_path / "jpg" / "shards").iterdir()) < sum(
        f.stat().st_size for f in (tmp_path / "raw" / "videos").glob("*.npy")) / 2  # tar+JPEG headers ~1 KB


def test_one_finish_changes_the_look_of_the_tours_not_their_paths(tmp_path):
    over = ["dataset=syn", "scale=tiny", "dataset.n_houses=1", "dataset.tours_per_house=1",
            "dataset.workers=1", "scale.image_size=24"]
    stores = {}
    for p in (0.0, 1.0):
        cfg = compose_cfg([*over, f"sim.one_finish={p}"])
        stores[p] = build_dataset(cfg.dataset, cfg.scale, cfg.sim, tmp_path / f"syn_{p}")
    plain, one = stores[0.0], stores[1.0]
    assert "one_finish" not in plain.info["params"] and one.info["params"]["one_finish"] == 1.0
    (name,) = [v.name for v in plain.videos]
    assert [v.name for v in one.videos] == [name]
    np.testing.assert_array_equal(plain.meta(name, ["pose"])["pose"], one.meta(name, ["pose"])["pose"])
    assert not np.array_equal(plain.frames(name), one.frames(name))     # same route, other walls and floors


def test_the_v2_style_reaches_the_data_sources_and_their_params(tmp_path):
    over = ["dataset=syn", "scale=tiny", "dataset.n_houses=1", "dataset.tours_per_house=1",
            "dataset.workers=1", "scale.image_size=24"]
    stores = {}
    for style in ("v1", "v2"):
        cfg = compose_cfg([*over, f"sim.style={style}"])
        stores[style] = build_dataset(cfg.dataset, cfg.scale, cfg.sim, tmp_path / f"syn_{style}")
    assert "style" not in stores["v1"].info["params"] and stores["v2"].info["params"]["style"] == "v2"
    (a,), (b,) = ([v.name for v in s.videos] for s in stores.values())
    fa, fb = np.asarray(stores["v1"].frames(a)), np.asarray(stores["v2"].frames(b))
    assert fa.shape != fb.shape or not np.array_equal(fa, fb)                 # the fixtures are seen


def test_build_yt_from_folder_and_errors(tmp_path):
    write_pattern_video(tmp_path / "videos" / "a.mp4", seconds=4, fps=30, size=(64, 48))
    cfg = compose_cfg(["dataset=yt", "scale=tiny"])
    st = build_dataset(cfg.dataset, cfg.scale, cfg.sim, tmp_path / "yt", video_dir=tmp_path / "videos")
    assert st.source == "yt" and st.image_size == cfg.scale.image_size and st.total_frames == 3
    bad = OmegaConf.to_container(cfg.dataset, resolve=True)
    bad["sample_evry_s"] = 2
    with pytest.raises(ValueError, match="sample_evry_s"):
        build_dataset(bad, cfg.scale, cfg.sim, tmp_path / "x")
    with pytest.raises(ValueError, match="unknown dataset name"):
        build_dataset({"name": "youtube"}, cfg.scale, cfg.sim, tmp_path / "x")
    frames = st.frames(st.videos[0].name)
    assert frames.dtype == np.uint8 and frames.shape[1:] == (1, cfg.scale.image_size, cfg.scale.image_size, 3)


def test_yt_refuses_a_sampling_interval_that_would_read_repeated_walkthrough_frames(tmp_path):
    # the walkthrough renders every 45th frame (1.5 s at 30 fps): sampling every 1.0 s (30 frames) would read
    # repeats of the frame before; the error names both keys before anything is built
    cfg = compose_cfg(["dataset=yt", "scale=tiny", "dataset.sample_every_s=1.0"])
    with pytest.raises(ValueError, match=r"sample_every_s=1.0.*render_every=45"):
        build_dataset(cfg.dataset, cfg.scale, cfg.sim, tmp_path / "yt")
    assert not any(tmp_path.iterdir())
    ok = compose_cfg(["dataset=yt", "scale=tiny", "scale.walkthrough.render_every=10"])
    check_fresh_samples(dataset_config("walkthrough", ok.scale), 1.0)   # 30 frames, a multiple of 10: fine


def test_room_order_starts_at_the_entrance_and_covers_connected_rooms():
    for house in make_split(0, "video", 4, progress=False):
        order = room_order(house)
        kinds = [r.kind for r in house.rooms]
        assert order[0] == (kinds.index("entrance") if "entrance" in kinds else 0)
        assert sorted(order) == list(range(len(house.rooms)))  # generated houses are connected
