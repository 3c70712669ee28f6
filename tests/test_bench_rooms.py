"""`python -m vlv.bench rooms`: the labels, features and scores of room recognition, with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vlv.bench import rooms
from vlv.bench.rooms import (
    CATEGORIES,
    COLOUR_DIM,
    HIST_BINS,
    NUM_TYPES,
    RoomViews,
    colour_features,
    fit_classifier,
    object_features,
    render_split,
    scores,
    view_label,
)
from vlv.sim.agent import Pose
from vlv.sim.classes import CAMERA_HEIGHT, ROOM_TYPES, seg_id
from vlv.sim.room_maps import NONE, pixel_rays


def test_a_views_label_is_the_type_covering_most_of_its_labelled_pixels() -> None:
    m = np.full((4, 4), NONE, np.int8)
    m[:2] = ROOM_TYPES.index("kitchen")        # 8 pixels
    m[2, :3] = ROOM_TYPES.index("hallway")     # 3 pixels; 5 see no room and do not count
    assert view_label(m) == (ROOM_TYPES.index("kitchen"), pytest.approx(8 / 11))
    assert view_label(np.full((4, 4), NONE, np.int8)) == (-1, 0.0)


def test_objects_in_view_are_those_over_the_visibility_threshold() -> None:
    seg = np.zeros((100, 100), np.int16)
    seg[:10, :10] = seg_id("chair")            # 1% of the view
    seg[50, :10] = seg_id("sink")              # 0.1%: under MIN_VISIBLE_PIXELS (0.2%)
    f = object_features(seg)
    assert f.shape == (len(CATEGORIES),)
    assert np.flatnonzero(f).tolist() == [CATEGORIES.index("chair")]
    assert all(CATEGORIES.index(c) == seg_id(c) - 1 for c in CATEGORIES)   # feature k is segmentation id k+1


def test_colour_features_split_floor_from_wall_by_height() -> None:
    """Rows whose rays go down are given the depth that lands them on the floor (z = 0), the others a
    depth of 1 m (z between 1.25 and 2.25 m, wall): the floor is pure red, the wall pure blue."""
    size = 16
    _, u = pixel_rays(size)
    down = u < 0
    depth = np.where(down, -CAMERA_HEIGHT / np.where(down, u, -1.0), 1.0)
    rgb = np.zeros((size, size, 3), np.uint8)
    rgb[down] = (255, 0, 0)
    rgb[~down] = (0, 0, 255)
    seg = np.zeros((size, size), np.int16)
    f = colour_features(rgb, seg, depth, Pose(1.0, 2.0, 0.3), wall_height=2.6)
    assert f.shape == (COLOUR_DIM,)
    floor, wall = f[:3 * HIST_BINS].reshape(3, HIST_BINS), f[3 * HIST_BINS:].reshape(3, HIST_BINS)
    np.testing.assert_allclose(floor[:, [0, -1]], [[0, 1], [1, 0], [1, 0]])   # R all in the top bin
    np.testing.assert_allclose(wall[:, [0, -1]], [[1, 0], [1, 0], [0, 1]])    # B all in the top bin
    seg[:] = seg_id("bed")                                                    # objects are neither
    assert not colour_features(rgb, seg, depth, Pose(1.0, 2.0, 0.3), 2.6).any()


def test_scores_of_a_known_prediction() -> None:
    true = np.array([0, 0, 1, 1, 1, 5])
    pred = np.array([0, 1, 1, 1, 0, 5])
    s = scores(true, pred)
    assert s["top1"] == pytest.approx(4 / 6, abs=1e-4)
    assert s["recall"]["entrance"] == 0.5 and s["recall"]["living_room"] == pytest.approx(2 / 3, abs=1e-4)
    assert s["recall"]["bedroom"] == 1.0 and s["recall"]["kitchen"] is None
    cm = np.asarray(s["confusion"])
    assert cm.shape == (NUM_TYPES, NUM_TYPES) and cm.sum() == 6 and cm[1, 0] == 1 and cm[0, 1] == 1


def test_the_feature_classifier_learns_a_type_written_in_one_feature() -> None:
    rng = np.random.default_rng(0)
    n = 800
    label = rng.integers(0, NUM_TYPES, n)
    colour = rng.random((n, COLOUR_DIM)).astype(np.float32) * 0.1
    colour[np.arange(n), label] += 1.0                        # feature k is high for type k
    views = RoomViews(np.zeros((n, 4, 4, 3), np.uint8), label, colour,
                      np.zeros((n, len(CATEGORIES)), np.float32), np.ones(n, np.float32))
    net, info = fit_classifier(views, "colour", epochs=15, progress=False)
    assert info["val_top1"] > 0.95 and info["train_views"] == 720
    with pytest.raises(ValueError, match="unknown inputs"):
        fit_classifier(views, "depth", epochs=1, progress=False)


def test_rendered_views_are_cached_per_house_and_a_damaged_file_is_rendered_again(tmp_path, monkeypatch,
                                                                                   capsys) -> None:
    monkeypatch.setenv("VLV_ROOT", str(tmp_path))
    a = render_split(0, "test", 10, 16, seed=3, progress=False)
    files = sorted(rooms.cache_dir().glob("*.npz"))
    assert len(a) == 10 and len(files) == 5                   # E_test has 5 houses, 2 views each
    assert set(np.unique(a.label)) <= set(range(NUM_TYPES)) and (a.share > 0).all()
    files[0].write_bytes(b"not an npz")
    b = render_split(0, "test", 10, 16, seed=3, progress=False)
    assert "unreadable" in capsys.readouterr().out
    np.testing.assert_array_equal(a.rgb, b.rgb)               # the same views, rendered again
    np.testing.assert_array_equal(a.label, b.label)


def test_rooms_bench_quick_prints_every_input_and_json_last(tmp_path, monkeypatch, capsys) -> None:
    from vlv.bench.__main__ import main

    monkeypatch.setenv("VLV_ROOT", str(tmp_path))
    out = tmp_path / "rooms.json"
    main(["rooms", "--quick", "--out", str(out), "--plot", str(tmp_path / "rooms.png")])
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(last["results"]) == {"majority", "rgb_16", "colour", "objects"}
    assert last["train_views"] == 120 and last["test_views"] == 40
    assert last["complete"] and json.loads(out.read_text()) == last
    assert (tmp_path / "rooms.png").stat().st_size > 0
    with pytest.raises(SystemExit, match="powers of two"):
        main(["rooms", "--sizes", "48"])
