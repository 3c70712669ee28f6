"""Episode sampling (class/difficulty quotas, start validity) and bit-identical storage."""

from __future__ import annotations

import collections
import json
import math

import numpy as np
import pytest

from vlv.sim.agent import Pose
from vlv.sim.classes import SUCCESS_DISTANCE, class_index
from vlv.sim.episodes import (
    PAPER_CLASS_COUNTS,
    PAPER_DIFFICULTY_COUNTS,
    allocate,
    difficulty_of,
    largest_remainder,
    load_episodes,
    make_episode,
    sample_episodes,
    save_episodes,
)
from vlv.sim.fixtures import two_room_house
from vlv.sim.grid import NavGrid

NO_COUCH = (200, 250, 0, 125, 300)    # the fixture has no couch


def test_difficulty_labels() -> None:
    assert [difficulty_of(d) for d in (0.5, 3.0, 3.0001, 5.0, 5.01, 15.0)] == [
        "easy", "easy", "medium", "medium", "hard", "hard"]
    for bad in (15.5, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="distance"):
            difficulty_of(bad)
    ep = make_episode(3, 0, "test", Pose(1.0, 2.0, 0.5), 4, 4.25)
    # the paper's SPL reference is the start's geodesic distance to the nearest instance itself
    assert ep.shortest_path == pytest.approx(4.25) and ep.difficulty == "medium"
    assert ep.target_name == "toilet"
    assert make_episode(3, 0, "test", Pose(1.0, 2.0, 0.5), 4, 0.4).shortest_path == pytest.approx(0.4)


def test_allocation_matches_the_paper_exactly() -> None:
    table = allocate(1075)
    assert table.sum(1).tolist() == list(PAPER_CLASS_COUNTS)
    assert table.sum(0).tolist() == list(PAPER_DIFFICULTY_COUNTS)
    assert (table >= 0).all()
    small = allocate(43)                       # proportions kept by largest remainder
    assert small.sum() == 43
    assert small.sum(1).tolist() == largest_remainder(43, PAPER_CLASS_COUNTS) == [8, 10, 8, 5, 12]
    assert small.sum(0).tolist() == largest_remainder(43, PAPER_DIFFICULTY_COUNTS) == [13, 13, 17]
    assert largest_remainder(10, (1, 1, 1)) == [4, 3, 3]
    with pytest.raises(ValueError, match="weights"):
        largest_remainder(5, (0, 0))


def test_sampled_episodes_have_valid_starts_and_exact_counts() -> None:
    houses = [two_room_house(seed=0), two_room_house(seed=1)]
    grids = [NavGrid.from_house(h) for h in houses]
    eps = sample_episodes(houses, 1075, seed=0, class_counts=NO_COUCH)
    assert len(eps) == 1075
    by_class = collections.Counter(e.target for e in eps)
    expect = dict(zip(range(5), largest_remainder(1075, NO_COUCH), strict=True))
    assert {c: by_class.get(c, 0) for c in range(5)} == expect
    by_diff = collections.Counter(e.difficulty for e in eps)
    want = allocate(1075, NO_COUCH).sum(0)
    # the fixture is small: every class still offers all three bands, so the mix is exact
    assert [by_diff[d] for d in ("easy", "medium", "hard")] == want.tolist()
    for e in eps[:200]:
        g = grids[e.house_index]
        assert houses[e.house_index].seed == e.house_seed
        assert g.is_navigable(e.start.x, e.start.y)
        d = g.distance_to_class(e.start.x, e.start.y, e.target)
        assert d == pytest.approx(e.start_distance, abs=1e-3)
        assert SUCCESS_DISTANCE < e.start_distance <= 15.0
        assert e.difficulty == difficulty_of(e.start_distance)
        assert -math.pi < e.start.yaw <= math.pi
    assert len({round(e.start.yaw, 6) for e in eps}) > 1000          # random yaw
    assert {e.house_index for e in eps} == {0, 1}


def test_sampling_is_deterministic_and_shifts_impossible_bands() -> None:
    h = [two_room_house()]
    a = sample_episodes(h, 30, seed=7, class_counts=NO_COUCH)
    b = sample_episodes(h, 30, seed=7, class_counts=NO_COUCH)
    c = sample_episodes(h, 30, seed=8, class_counts=NO_COUCH)
    assert a == b and a != c
    # with the door closed only the toilet's own room reaches the toilet
    closed = [two_room_house(door=False)]
    eps = sample_episodes(closed, 20, seed=0, class_counts=(0, 0, 0, 0, 1), difficulty_mix=(0, 0, 1))
    assert len(eps) == 20 and all(e.target == class_index("toilet") for e in eps)
    # the toilet's room is 4 x 4 m: no start is 5-15 m away, so the hard quota moves to medium
    assert {e.difficulty for e in eps} == {"medium"}
    with pytest.raises(ValueError, match="couch"):
        sample_episodes(h, 10, seed=0)                    # default mix asks for couches


def test_save_load_bit_identical(tmp_path) -> None:
    eps = sample_episodes([two_room_house()], 25, seed=3, class_counts=NO_COUCH)
    path = save_episodes(tmp_path / "sub" / "episodes.json", eps)
    back = load_episodes(path)
    assert back == eps
    for e, f in zip(eps, back, strict=True):
        assert e.start.yaw.hex() == f.start.yaw.hex() and e.start_distance.hex() == f.start_distance.hex()
    assert not [p for p in path.parent.iterdir() if p.name != "episodes.json"]   # no temp files left
    with pytest.raises(FileNotFoundError, match="missing.json"):
        load_episodes(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"version": 1, "episodes": [{"house_seed": 1}]}))
    with pytest.raises(ValueError, match="bad.json"):
        load_episodes(bad)


def test_bad_sampler_arguments() -> None:
    with pytest.raises(ValueError, match="class_counts"):
        sample_episodes([two_room_house()], 5, 0, class_counts=(1, 2))
    with pytest.raises(ValueError, match="World or a House"):
        sample_episodes(["house"], 5, 0)
    with pytest.raises(ValueError, match="n must be"):
        sample_episodes([two_room_house()], -1, 0)
    assert np.array_equal(allocate(0), np.zeros((5, 3), dtype=int))


def test_paper_counts_on_the_generated_test_split() -> None:
    from vlv.sim.splits import make_split

    houses = make_split(0, "test", progress=False)
    eps = sample_episodes(houses, 1075, seed=0)
    by_class = collections.Counter(e.target for e in eps)
    assert [by_class[c] for c in range(5)] == list(PAPER_CLASS_COUNTS)
    by_diff = collections.Counter(e.difficulty for e in eps)
    got = np.array([by_diff[d] for d in ("easy", "medium", "hard")])
    assert np.abs(got - np.array(PAPER_DIFFICULTY_COUNTS)).max() <= 25
    assert {e.house_index for e in eps} == set(range(5))
    assert all(SUCCESS_DISTANCE < e.start_distance <= 15.0 for e in eps)
