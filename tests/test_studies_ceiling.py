"""The ceiling measurements against known answers in the two-room fixture (bedroom west, bathroom
east, one door at (4.05, 2.0)), the probe's intervals, and a smoke run of the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from vlv.nav.agents import value_batch
from vlv.sim.agent import Pose
from vlv.sim.classes import ROOM_TYPES, TARGET_CLASSES
from vlv.sim.fixtures import two_room_house
from vlv.sim.room_maps import NONE, back_project, room_type_map
from vlv.sim.world import World
from vlv.studies.ceiling import main
from vlv.studies.ceiling_fit import RegressorValueFunction, fit_regressor, render_view_set
from vlv.studies.probe import YAWS, direction_probe, probe_poses, render_probe_frames, wilson_interval
from vlv.studies.room_graph import RoomGraphValueFunction, candidate_kinds, room_prior

TOILET = TARGET_CLASSES.index("toilet")
BED = TARGET_CLASSES.index("bed")


@pytest.fixture(scope="module")
def world():
    with World(two_room_house(), img_size=64) as w:
        yield w


def test_back_projection_lands_on_the_floor_and_walls(world) -> None:
    # camera at (2, 2) looking east through the door: the floor is z = 0, the room's north wall y = 4
    f = world.observe(Pose(2.0, 2.0, 0.0))
    pts = back_project(f.depth, 2.0, 2.0, 0.0)
    assert abs(pts[63, 32, 2]) < 0.01 and abs(pts[45, 32, 2]) < 0.01      # bottom rows see floor
    assert pts[32, 0, 1] == pytest.approx(4.0, abs=0.02)                  # far left: the north wall
    assert pts[32, 63, 1] == pytest.approx(0.0, abs=0.1)                  # far right: the south wall
    assert pts[0, 32, 2] == pytest.approx(2.6, abs=0.02)                  # top row: the ceiling


def test_room_type_map_labels_floor_pixels_by_room(world) -> None:
    # row 63 meets the floor 1.25 m ahead (x = 3.25, bedroom); row 45 about 2.86 m ahead, through
    # the door (x = 4.86, bathroom): the rows' rays fall 1.0 and 0.4375 units per unit forward
    f = world.observe(Pose(2.0, 2.0, 0.0))
    m = room_type_map(world.house, f.depth, 2.0, 2.0, 0.0)
    assert m.shape == (64, 64) and m.dtype == np.int8
    assert ROOM_TYPES[m[45, 32]] == "bathroom"
    assert ROOM_TYPES[m[63, 32]] == "bedroom"
    assert ROOM_TYPES[m[32, 0]] == "bedroom"        # the bedroom's own north wall, not the wall's far side
    assert not (m == NONE).any()                    # a closed house: every pixel sees some room
    # from the bathroom looking west, the same door shows the bedroom beyond
    f = world.observe(Pose(6.0, 2.0, math.pi))
    m = room_type_map(world.house, f.depth, 6.0, 2.0, math.pi)
    assert ROOM_TYPES[m[45, 32]] == "bedroom" and ROOM_TYPES[m[63, 32]] == "bathroom"


def test_room_prior_and_candidates() -> None:
    prior = room_prior([two_room_house()])
    kinds = candidate_kinds(prior)
    assert [ROOM_TYPES[k] for k in kinds[TOILET]] == ["bathroom"]
    assert [ROOM_TYPES[k] for k in kinds[BED]] == ["bedroom"]
    assert np.isnan(prior[:, ROOM_TYPES.index("kitchen")]).all()   # no kitchen in the fixture


def test_room_graph_points_at_the_door_from_the_bedroom(world) -> None:
    vf = RoomGraphValueFunction(room_prior([two_room_house()]))
    vf.bind(world)
    assert not vf.in_candidate_room(2.5, 1.0, TOILET) and vf.in_candidate_room(6.0, 2.0, TOILET)
    # from (2.5, 1.0) the door (4.05, 2.0) lies at atan2(1.0, 1.55) = 33 degrees: view 1 (30 deg)
    poses = np.array([[2.5, 1.0, a] for a in YAWS])
    frames = [world.observe(Pose(2.5, 1.0, a)) for a in YAWS]
    rgbs = np.stack([f.rgb for f in frames])
    v = value_batch(vf, rgbs, TOILET, poses)
    assert int(np.argmax(v)) == 1, v
    # from (2.0, 2.0), level with the door: due east
    v = value_batch(vf, rgbs, TOILET, np.array([[2.0, 2.0, a] for a in YAWS]))
    assert int(np.argmax(v)) == 0, v


def test_room_graph_falls_back_to_the_rooms_a_house_has(world) -> None:
    # tables live in dining rooms, sometimes in bathrooms; the fixture has no dining room
    prior = np.zeros((len(TARGET_CLASSES), len(ROOM_TYPES)))
    table = TARGET_CLASSES.index("dining_table")
    prior[table, ROOM_TYPES.index("dining_room")] = 1.0
    prior[table, ROOM_TYPES.index("bathroom")] = 0.3
    vf = RoomGraphValueFunction(prior)
    vf.bind(world)
    assert vf.in_candidate_room(6.0, 2.0, table) and not vf.in_candidate_room(2.0, 2.0, table)
    v = vf.values(torch.zeros(12, 3, 8, 8), torch.full((12,), table), np.array([[2.0, 2.0, a] for a in YAWS]))
    assert int(np.argmax(v)) == 0


def test_wilson_interval_contains_the_estimate_and_shrinks() -> None:
    widths = []
    for n in (10, 100, 1000):
        lo, hi = wilson_interval(3 * n // 10, n)
        assert lo < 0.3 < hi
        widths.append(hi - lo)
    assert widths[0] > widths[1] > widths[2]
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(5, 4)


def test_probe_intervals_and_a_trained_regressor_plug_in(world) -> None:
    poses = probe_poses([world], per_world=12, seed=3)
    frames = render_probe_frames([world], poses, progress=False)
    views = render_view_set([world.house], 40, seed=0, img_size=64, progress=False)
    assert views.rooms.shape == (40, 64, 64) and views.target.shape == (40, 5)
    assert ((views.target >= 0) & (views.target <= 1)).all()
    for inp in ("rooms", "seg", "rgb"):
        net, info = fit_regressor(views, inp, epochs=1, batch=16, progress=False)
        assert info["train_views"] == 36 and info["val_views"] == 4
        scores = direction_probe(RegressorValueFunction(net, inp), [world], poses, frames=frames,
                                 progress=False)
        assert scores["n"] == len(poses)
        for key in ("within_30", "within_30_hidden", "within_30_visible"):
            if scores[key] is not None:
                lo, hi = scores[key + "_ci"]
                assert lo <= scores[key] <= hi
    with pytest.raises(ValueError, match="needs_frames"):
        value_batch(RegressorValueFunction(net, "seg"), frames.rgb[0], 0, np.zeros((12, 3)))


def test_cli_smoke(tmp_path, capsys) -> None:
    torch.set_num_threads(1)
    out = tmp_path / "ceiling.jsonl"
    assert main(["--houses", "1", "--per-house", "3", "--train-houses", "2", "--views-per-house", "12",
                 "--in-dist-views", "0", "--epochs", "1", "--inputs", "seg", "--out", str(out)]) == 0
    lines = [json.loads(s) for s in out.read_text().splitlines()]
    names = ["chance", "random", "oracle", "room_graph", "room_graph_walls_only", "seg"]
    assert [d["name"] for d in lines] == names
    assert lines[5]["train_houses"] == "video[0:2]" and lines[5]["train_views"] == 22
    assert "within_30_hidden_ci" in lines[2] and all(math.isfinite(d.get("contrast", 0)) for d in lines)
    with pytest.raises(SystemExit):
        main(["--train-split", "train"])
