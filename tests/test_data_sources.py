"""The generated sources on the hand-made two-room house: counts, shapes, replay, noise rate, resume,
walkthrough mp4 -> ingestion, and the datasets (with DataLoader workers)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from vlv.data.datasets import PairDataset, QuadrupleDataset, TrajectoryDataset
from vlv.data.filters import FilterConfig
from vlv.data.ingest import ingest_videos
from vlv.data.sources.interaction import episode_lengths, generate_interaction
from vlv.data.sources.tour_planner import run_tour
from vlv.data.sources.tours import generate_syn
from vlv.data.sources.videographer import room_order
from vlv.data.sources.walkthrough import generate_walkthrough
from vlv.sim.agent import Pose
from vlv.sim.classes import FORWARD, NUM_CLASSES
from vlv.sim.fixtures import two_room_house
from vlv.sim.grid import NavGrid
from vlv.sim.optimal import actions_to_success
from vlv.sim.world import World

S = 32
HOUSES = [two_room_house(seed=0), two_room_house(seed=1)]


@pytest.fixture(scope="module")
def interaction(tmp_path_factory):
    root = tmp_path_factory.mktemp("interaction")
    return generate_interaction(root, 0, 2, 150, S, seed=3, workers=1, houses=HOUSES)


@pytest.fixture(scope="module")
def syn(tmp_path_factory):
    root = tmp_path_factory.mktemp("syn")
    return generate_syn(root, 0, 2, 3, S, seed=5, workers=2, houses=HOUSES, min_geodesic=3.0)


def test_episode_lengths_sum_exactly():
    rng = np.random.default_rng(0)
    for n in (2, 7, 150, 1001):
        ls = episode_lengths(n, 10, 60, rng)
        assert sum(ls) == n and all(x >= 2 for x in ls)
        assert all(10 <= x <= 69 for x in ls[:-1]) or len(ls) == 1


def test_interaction_counts_shapes_and_actions(interaction):
    st = interaction
    assert st.source == "interaction" and st.views == 1 and st.total_frames == 150
    assert {v.info["house"] for v in st.videos} == {0, 1}
    actions = []
    for v in st.videos:
        f, m = st.frames(v.name), st.meta(v.name)
        t = v.length
        assert f.shape == (t, 1, S, S, 3)
        assert m["action"].shape == (t - 1,) and m["action"].dtype == np.int8
        assert m["pose"].shape == (t, 3) and m["depth"].shape == (t, S, S) and m["depth"].dtype == np.float16
        assert m["visible"].shape == (t, NUM_CLASSES) and m["dist"].shape == (t, NUM_CLASSES)
        actions.append(m["action"])
    a = np.concatenate(actions)
    assert abs(np.mean(a == FORWARD) - 0.6) < 0.15 and set(np.unique(a)) <= {0, 1, 2}


def test_interaction_is_deterministic_and_resumes(interaction, tmp_path):
    again = generate_interaction(tmp_path / "b", 0, 2, 150, S, seed=3, workers=1, houses=HOUSES)
    assert [(v.name, v.frames_sha256) for v in again.videos] == [
        (v.name, v.frames_sha256) for v in interaction.videos
    ]
    shard = tmp_path / "b" / again.videos[0].shard
    mtime = shard.stat().st_mtime_ns
    resumed = generate_interaction(tmp_path / "b", 0, 2, 150, S, seed=3, workers=1, houses=HOUSES)
    assert shard.stat().st_mtime_ns == mtime and len(resumed.videos) == len(again.videos)
    other = generate_interaction(tmp_path / "c", 0, 1, 30, S, seed=4, workers=1, houses=HOUSES)
    assert other.videos[0].frames_sha256 != again.videos[0].frames_sha256
    with pytest.raises(ValueError, match="action_probs"):
        generate_interaction(tmp_path / "d", 0, 1, 30, S, action_probs=(0.5, 0.5, 0.5), houses=HOUSES)


def test_syn_tours_replay_to_stored_poses(syn):
    st = syn
    assert st.source == "syn" and st.views == 4 and len(st.videos) == 6
    with World(HOUSES[0], S) as world:
        for v in st.videos:
            m, t = st.meta(v.name), v.length
            assert st.frames(v.name).shape == (t, 4, S, S, 3)
            assert m["dist_next"].shape == (t, 3, NUM_CLASSES) and m["visible"].dtype == bool
            assert v.info["reached"] and v.info["geodesic"] >= 3.0
            pose = Pose(*map(float, m["pose"][0]))
            for k, a in enumerate(m["action"]):
                pose, collided = world.step(pose, int(a))
                assert collided == m["collided"][k]
                np.testing.assert_allclose(pose, m["pose"][k + 1], atol=1e-4)
            # ground-truth distances agree with the grid, including after each move action
            x, y, yaw = map(float, m["pose"][1])
            assert m["dist"][1, 4] == pytest.approx(world.grid.distance_to_class(x, y, 4), abs=1e-4)
            q, _ = world.step(Pose(x, y, yaw), FORWARD)
            assert m["dist_next"][1, FORWARD, 4] == pytest.approx(
                world.grid.distance_to_class(q.x, q.y, 4), abs=1e-4
            )
            assert m["steps_next"][1, FORWARD, 4] == actions_to_success(world.grid, q.x, q.y, q.yaw, 4)
    # the four views differ (front, left, back, right)
    f = st.frames(st.videos[0].name)
    assert len({f[0, v].tobytes() for v in range(4)}) == 4
    # resume: a second call finds every tour finished and rewrites nothing
    shard = st.root / st.videos[0].shard
    mtime = shard.stat().st_mtime_ns
    again = generate_syn(st.root, 0, 2, 3, S, seed=5, workers=2, houses=HOUSES, min_geodesic=3.0)
    assert shard.stat().st_mtime_ns == mtime and [v.name for v in again.videos] == [v.name for v in st.videos]


def test_noise_rate_and_no_noise_planner():
    grid = NavGrid.from_house(HOUSES[0])
    rng = np.random.default_rng(0)
    for noise in (0.2, 0.0):
        flags, reached = [], 0
        for _ in range(120):
            a, b = grid.sample_navigable(rng), grid.sample_navigable(rng)
            poses, acts, rnd, _ = run_tour(grid, Pose(*a, rng.uniform(-math.pi, math.pi)), b, rng, noise)
            flags += rnd
            reached += grid.sample_field(grid.distance_field(*b), poses[-1].x, poses[-1].y) <= 0.25
        rate = float(np.mean(flags))
        assert abs(rate - noise) < 0.03, rate
        assert reached >= 115


def test_datasets_and_loader_with_two_workers(interaction, syn, tmp_path):
    pairs = PairDataset(interaction)
    assert len(pairs) == sum(v.length - 1 for v in interaction.videos)
    item = pairs[5]
    v0 = interaction.videos[0]
    assert item["obs"].shape == (3, S, S) and item["obs"].dtype == torch.uint8
    assert int(item["action"]) == int(interaction.meta(v0.name)["action"][5])
    np.testing.assert_array_equal(
        item["next_obs"].permute(1, 2, 0).numpy(), interaction.frames(v0.name)[6, 0]
    )
    seen = []
    for batch in DataLoader(pairs, batch_size=16, num_workers=2, shuffle=True):
        assert batch["obs"].shape[1:] == (3, S, S)
        seen += batch["index"].tolist()
    assert sorted(seen) == list(range(len(pairs)))
    traj = TrajectoryDataset(syn, view=None)[1]
    assert traj["frames"].shape == (syn.videos[1].length, 4, 3, S, S) and traj["action"].dtype == torch.int64
    labels = tmp_path / "labels"
    labels.mkdir()
    rng = np.random.default_rng(0)
    for v in syn.videos:
        np.savez(
            labels / f"{v.name}.npz",
            action=rng.integers(0, 3, v.length - 1),
            action_conf=rng.random(v.length - 1).astype(np.float32),
            reward=rng.random((v.length, NUM_CLASSES)).astype(np.float32),
        )
    quad = QuadrupleDataset(syn, labels, views="pano")
    q = quad[3]
    assert q["obs"].shape == (12, S, S) and q["reward"].shape == (NUM_CLASSES,)
    z = np.load(labels / f"{syn.videos[0].name}.npz")
    np.testing.assert_allclose(q["reward"].numpy(), z["reward"][4])
    assert int(q["action"]) == int(z["action"][3])
    np.testing.assert_array_equal(
        q["obs"][3:6].permute(1, 2, 0).numpy(), syn.frames(syn.videos[0].name)[3, 1]
    )
    assert QuadrupleDataset(syn, labels)[0]["obs"].shape == (3, S, S)
    assert len(list(DataLoader(quad, batch_size=8, num_workers=2))) == math.ceil(len(quad) / 8)
    with pytest.raises(ValueError, match="4-view"):
        QuadrupleDataset(interaction, labels, views="pano")
    (labels / f"{syn.videos[0].name}.npz").unlink()
    with pytest.raises(FileNotFoundError, match=syn.videos[0].name):
        QuadrupleDataset(syn, labels)


def test_walkthrough_mp4_is_ingested_with_expected_frames(tmp_path):
    assert room_order(HOUSES[0]) == [0, 1]
    out = generate_walkthrough(
        tmp_path / "wt",
        0,
        1,
        1,
        seconds=5.0,
        fps=30,
        render_every=9,
        width=64,
        height=48,
        workers=1,
        houses=HOUSES[:1],
    )
    mp4 = out / "wt0000_h0.mp4"
    side = json.loads((out / "wt0000_h0.traj.json").read_text())
    assert mp4.is_file() and len(side["frames"]) == 150 and side["fps"] == 30
    track = np.array(side["frames"])
    assert track[:, 3].min() >= 1.4 and track[:, 3].max() <= 1.72
    assert 70 <= side["hfov_deg"] <= 100
    speed = np.hypot(*np.diff(track[:, :2], axis=0).T) * 30
    assert speed.max() <= 1.25
    grid = NavGrid.from_house(HOUSES[0])
    assert all(grid.is_navigable(x, y) for x, y in track[:, :2])
    st = ingest_videos(
        out,
        tmp_path / "yt",
        image_size=S,
        filters=FilterConfig(dark_threshold=0, blur_threshold=0, duplicate_threshold=0),
    )
    assert [v.length for v in st.videos] == [4]  # samples at 0, 1.5, 3.0, 4.5 s of a 5 s video
    mtime = mp4.stat().st_mtime_ns
    generate_walkthrough(
        tmp_path / "wt",
        0,
        1,
        1,
        seconds=5.0,
        fps=30,
        render_every=9,
        width=64,
        height=48,
        workers=1,
        houses=HOUSES[:1],
    )
    assert mp4.stat().st_mtime_ns == mtime  # resumed, not re-rendered


def test_too_few_houses_is_an_error_that_names_the_source(tmp_path):
    """Each data source checks the houses it was given against the number it needs, before any frame
    is written, and says which source it was."""
    house = [two_room_house()]
    with pytest.raises(ValueError, match="interaction needs 2 houses, got 1"):
        generate_interaction(tmp_path / "i", 0, 2, 10, 32, houses=house)
    with pytest.raises(ValueError, match="syn needs 2 houses, got 1"):
        generate_syn(tmp_path / "s", 0, 2, 1, 32, houses=house)
    with pytest.raises(ValueError, match="walkthrough needs 2 houses, got 1"):
        generate_walkthrough(tmp_path / "w", 0, 2, 1, 1.0, houses=house)
    assert not any(tmp_path.iterdir())
