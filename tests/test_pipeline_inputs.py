"""Stage keys name a user's inputs by content: a video folder by its listing, weights files by sha256,
and the trainer settings that change a trained artifact."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

from tests.conftest import compose_cfg
from vlv.pipeline.cache import stage_info
from vlv.pipeline.inputs import cached_sha256, folder_listing, trainer_key, weights_key
from vlv.pipeline.stages import Pipeline


def test_weights_key_follows_the_bytes_not_the_path(tmp_path: Path):
    a = tmp_path / "a.pt"
    torch.save({"w": torch.zeros(3)}, a)
    key = weights_key(a, tmp_path / "cache")
    moved = tmp_path / "elsewhere" / "b.pt"
    moved.parent.mkdir()
    a.rename(moved)
    assert weights_key(moved, tmp_path / "cache") == key                   # moved: the same key
    torch.save({"w": torch.ones(3)}, moved)
    assert weights_key(moved, tmp_path / "cache") != key                   # new weights: a new key
    assert weights_key(None, tmp_path) is None


def test_hash_is_remembered_by_stat_and_misses_on_a_rewrite(tmp_path: Path):
    f = tmp_path / "v.mp4"
    f.write_bytes(b"x" * 1000)
    first = cached_sha256(f, tmp_path / "c")
    [memo] = list((tmp_path / "c" / ".hashes").iterdir())
    assert memo.read_text() == first
    st = f.stat()
    f.write_bytes(b"y" * 1000)                                  # same size, mtime put back: a new inode
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert cached_sha256(f, tmp_path / "c") != first


def test_folder_listing_names_content_and_relative_paths(tmp_path: Path):
    (tmp_path / "v" / "sub").mkdir(parents=True)
    (tmp_path / "v" / "a.mp4").write_bytes(b"aa")
    (tmp_path / "v" / "sub" / "b.MKV").write_bytes(b"bbb")
    (tmp_path / "v" / ".part.mp4").write_bytes(b"unfinished")
    (tmp_path / "v" / "notes.txt").write_text("not a video")
    (tmp_path / "v" / os.fsdecode(b"tour\xff.mp4")).write_bytes(b"c")
    listing = folder_listing(tmp_path / "v", ["mp4", "mkv"], None)
    assert [row[:2] for row in listing] == [["a.mp4", 2], ["sub/b.MKV", 3], ["tour\\xff.mp4", 1]]
    (tmp_path / "v").rename(tmp_path / "w")
    assert folder_listing(tmp_path / "w", ["mp4", "mkv"], None) == listing


def test_trainer_key_records_what_changes_results():
    cpu = {"accelerator": "cpu", "devices": "auto", "strategy": "auto", "precision": "32-true",
           "log_every_n_steps": 10, "enable_progress_bar": True}
    plain = {"accelerator": "cpu", "devices": 1, "strategy": "auto", "precision": "32-true"}
    assert trainer_key(cpu) == plain                                 # `auto` resolved for this CPU
    assert trainer_key({**cpu, "log_every_n_steps": 1}) == plain     # logging does not change weights
    assert trainer_key({**cpu, "precision": 32}) == plain            # an alias of the same setting
    assert trainer_key({**cpu, "precision": "bf16-mixed"})["precision"] == "bf16-mixed"
    assert trainer_key({**cpu, "devices": 2, "strategy": "ddp"})["strategy"] == "ddp"


def test_model_and_detector_weights_are_keyed_by_sha256(tmp_path: Path):
    from vlv.pipeline.stages import Pipeline

    w = tmp_path / "trunk.pt"
    torch.save({"conv1.weight": torch.zeros(1)}, w)
    cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", f"paths.root={tmp_path}", "logger=csv",
                       f"model.pretrained_path={w}", "detector=coco_maskrcnn", f"detector.weights_path={w}"])
    p = Pipeline(cfg, tmp_path / "run")
    digest = f"sha256:{cached_sha256(w)}"
    assert p.by_content("model")["pretrained_path"] == digest
    assert p.by_content("detector")["weights_path"] == digest
    w.unlink()
    with pytest.raises(FileNotFoundError, match="pretrained_path=.*trunk.pt"):
        p.by_content("model")


def _write_videos(folder: Path, seeds: list[int]) -> None:
    from vlv.data.sources.videofile import write_pattern_video

    for s in seeds:
        write_pattern_video(folder / f"tour{s}.mp4", seconds=4, fps=10, size=(64, 48), seed=s)


@pytest.mark.slow
def test_adding_a_video_rebuilds_and_moving_the_folder_reuses(tmp_path: Path):
    """data, labels and learner follow the folder's content: a new video rebuilds all three; the same
    videos in a renamed folder reuse them (same keys, not rebuilt)."""
    from vlv.pipeline.stages import Pipeline

    def built(folder: Path) -> dict[str, dict]:
        cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", f"paths.root={tmp_path}", "logger=csv",
                           f"paths.output_dir={tmp_path / 'run'}", f"dataset.video_dir={folder}",
                           "model.num_workers=0"])
        p = Pipeline(cfg, tmp_path / "run")
        return {s: stage_info(p.get(s)) for s in ("data", "labels", "learner")}

    videos = tmp_path / "videos"
    _write_videos(videos, [0, 1])
    first = built(videos)
    _write_videos(videos, [2])
    added = built(videos)
    for stage in first:
        assert added[stage]["key"] != first[stage]["key"], stage
    videos.rename(tmp_path / "renamed")
    moved = built(tmp_path / "renamed")
    assert moved == added                                  # same keys and the same build records
    assert len(list((tmp_path / ".cache" / "vlv" / "data_yt").glob("*/.complete.json"))) == 2


def test_a_ppo_policy_loads_after_its_start_weights_moved(tmp_path: Path):
    """A PPO learner keyed by its trunk's start weights (by sha256) is reused after that file moved; its
    zip holds the trained weights and loads without the start file."""
    from vlv.learn.nets import make_trunk
    from vlv.rl.agent import load_ppo
    from vlv.rl.ppo import train_ppo
    from vlv.sim.agent import Pose
    from vlv.sim.classes import class_index
    from vlv.sim.episodes import make_episode
    from vlv.sim.fixtures import two_room_house
    from vlv.sim.world import World

    start = tmp_path / "trunk.pt"
    torch.save(make_trunk("small", 8).state_dict(), start)
    house = two_room_house()
    with World(house, 24) as w:
        ep = make_episode(0, 0, "train", Pose(3.4, 3.0, 0.0), class_index("bed"),
                          w.grid.distance_to_class(3.4, 3.0, class_index("bed")))
    policy = {"sensors": "rgbd", "rgb_encoder": "resnet", "rgb_arch": "small", "rgb_width": 8,
              "rgb_layers": 2, "cnn_dim": 16, "features_dim": 16, "lstm_hidden": 16,
              "pretrained_path": str(start), "n_steps": 16, "n_minibatches": 2, "n_epochs": 1,
              "lr": 1e-3, "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.01,
              "vf_coef": 0.5, "max_grad_norm": 0.5, "device": "cpu"}
    env = {"houses": [house], "episodes": [ep], "img_size": 24, "max_steps": 6, "reward": "sparse",
           "allow_stop": True}
    path = train_ppo(policy, env, tmp_path / "ppo", frames=16, progress=False)
    weights = {k: v.clone() for k, v in load_ppo(path).policy.state_dict().items()}
    start.rename(tmp_path / "moved.pt")
    again = load_ppo(path).policy.state_dict()
    assert all(torch.equal(again[k], weights[k]) for k in weights)


def _walkthrough_key(overrides: list[str]) -> str:
    """The walkthrough stage's key for a composed vlv_yt run: known from the config, nothing is built."""
    return Pipeline(compose_cfg(["+experiment=vlv_yt", *overrides]), "/nonexistent").key("walkthrough")


def test_walkthrough_key_follows_the_resolved_render_interval():
    default = _walkthrough_key([])
    assert _walkthrough_key(["scale.walkthrough.render_every=45"]) == default  # spelt out
    assert _walkthrough_key(["scale.walkthrough.render_every=9"]) != default


def test_calibration_key_holds_what_calibration_reads_of_eval():
    def key(*overrides: str) -> str:
        cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", *overrides])
        return Pipeline(cfg, "/nonexistent").key("calibrate")

    default = key()
    # the E_test evaluation's settings and the worker count leave the calibration as it is
    assert key("eval.workers=1", "eval.episodes=7", "eval.pictures=0", "eval.bootstrap=10",
               "eval.stop=policy", "eval.classes=[bed]", "eval.split=video") == default
    # what choosing d_c reads changes it
    assert all(key(o) != default for o in ("eval.tau=0.5", "eval.max_steps=99", "eval.d_grid=[1.0]",
                                            "eval.calib_episodes=3", "eval.seed=1"))


def test_a_stage_version_bump_changes_its_key_and_its_dependants_only(monkeypatch):
    from vlv.pipeline import stages

    def keys() -> dict[str, str]:
        p = Pipeline(compose_cfg(["+experiment=vlv_yt", "scale=tiny"]), "/nonexistent")
        return {s: p.key(s) for s in ("walkthrough", "interaction", "detector", "data", "inverse", "learner")}

    before = keys()
    monkeypatch.setitem(stages.STAGE_VERSIONS, "walkthrough", stages.STAGE_VERSIONS["walkthrough"] + 1)
    after = keys()
    # the walkthrough and what reads it (data, then labels and the learner) change; nothing else does
    assert all(after[s] != before[s] for s in ("walkthrough", "data", "learner"))
    assert all(after[s] == before[s] for s in ("interaction", "detector", "inverse"))


def test_a_key_is_the_one_its_build_records(tmp_path: Path):
    """`Pipeline.key`, computed from the config alone before anything exists, is the key `get` files each
    built artifact under; a stage's needs (the walkthrough, for V_yt's data) are built before it."""
    cfg = compose_cfg(["+experiment=vlv_yt", "scale=tiny", f"paths.cache_dir={tmp_path / 'cache'}"])
    p = Pipeline(cfg, tmp_path / "run")
    keys = {s: p.key(s) for s in ("walkthrough", "data")}
    assert [(r["stage"], r["built"]) for r in p.plan(["labels"])] == [
        ("walkthrough", False), ("data", False), ("interaction", False), ("inverse", False),
        ("detector", False), ("labels", False)]   # upstream first, nothing built by planning
    data = p.get("data")
    assert [r["built"] for r in p.plan(["data"])] == [True, True]
    assert list(p.artifact_paths()) == ["walkthrough", "data"]
    for stage, path in (("walkthrough", p.get("walkthrough")), ("data", data)):
        assert path.name == keys[stage] == stage_info(path)["key"]


def test_plan_cli_lists_what_a_run_would_build(tmp_path: Path, capsys):
    """`python -m vlv.pipeline.plan`: the stages upstream first, nothing built."""
    from vlv.pipeline.plan import main

    main(["+experiment=strong_sup", "scale=tiny", f"paths.cache_dir={tmp_path}"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["stage", "built", "artifact"]
    rows = [line.split() for line in lines[1:]]
    assert [r[0] for r in rows] == ["data", "detector", "pretrain", "learner", "calibrate", "evaluate"]
    assert all(r[1] == "no" and r[2].startswith(str(tmp_path)) for r in rows[:-1]) and rows[-1][1] == "-"
    with pytest.raises(ValueError, match="model.gamma"):   # a bad value fails as vlv.train's would
        main(["+experiment=vlv_yt", "scale=tiny", "model.gamma=1.5"])
