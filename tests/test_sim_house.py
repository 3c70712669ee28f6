"""The house generator: determinism, floor plans, reachability, walls, splits, pictures and the CLI."""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import sys
import time
from collections import deque

import cv2
import numpy as np
import pytest
from omegaconf import OmegaConf

from tests.sim_geometry import corners, in_wall
from vlv.sim.classes import AGENT_RADIUS, SUCCESS_DISTANCE, TARGET_CLASSES
from vlv.sim.generate import generate_house, main
from vlv.sim.house import House
from vlv.sim.splits import SPLITS, make_split, split_seeds
from vlv.sim.topdown import draw_topdown, rasterize, save_topdown


# ---------------------------------------------------------------------------- determinism, sizes
def test_same_seed_same_house_and_seeds_differ() -> None:
    a, b = generate_house(7), generate_house(7)
    assert a == b
    c = generate_house(8)
    assert c != a
    assert [r.rect for r in c.rooms] != [r.rect for r in a.rooms]


def test_same_house_in_another_process() -> None:
    """No dependence on Python's per-process string hashing or any global state."""
    code = ("import hashlib; from vlv.sim.generate import generate_house; "
            "print(hashlib.md5(repr(generate_house(5)).encode()).hexdigest())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONHASHSEED": "123"})
    assert out.stdout.strip() == hashlib.md5(repr(generate_house(5)).encode()).hexdigest()


def test_generation_is_fast() -> None:
    t = time.perf_counter()
    for s in range(100, 110):
        generate_house(s)
    assert (time.perf_counter() - t) / 10 < 0.5


def test_room_counts_and_types(houses: list[House]) -> None:
    counts = [len(h.rooms) for h in houses]
    assert min(counts) >= 5 and max(counts) <= 12
    assert min(counts) <= 6 and max(counts) >= 11          # the range is used, not one size
    assert len(generate_house(3, n_rooms=(5, 5)).rooms) == 5
    assert len(generate_house(3, n_rooms=(12, 12)).rooms) == 12
    for h in houses:
        kinds = {r.kind for r in h.rooms}
        assert {"bedroom", "bathroom", "living_room"} <= kinds
        assert kinds & {"dining_room", "kitchen"}


def test_room_sizes_realistic(houses: list[House]) -> None:
    dims: dict[str, list[tuple[float, float]]] = {}
    for h in houses:
        for r in h.rooms:
            x0, y0, x1, y1 = r.rect
            dims.setdefault(r.kind, []).append(tuple(sorted((x1 - x0, y1 - y0))))
    med = {k: np.median(np.array(v), axis=0) for k, v in dims.items()}
    assert 1.0 <= med["hallway"][0] <= 1.4                   # hallways are narrow
    assert 1.6 <= med["bathroom"][0] <= 2.8 and med["bathroom"][1] <= 4.2
    assert 2.7 <= med["bedroom"][0] <= 4.3
    assert med["living_room"][0] >= 3.7 and med["living_room"][1] >= 4.5
    for h in houses:
        x0, y0, x1, y1 = h.bounds
        assert max(x1 - x0, y1 - y0) >= 8.0 and max(x1 - x0, y1 - y0) <= 24.0
        assert min(x1 - x0, y1 - y0) >= 5.5


# ---------------------------------------------------------------------------- connectivity
def test_rooms_reachable_through_doors(houses: list[House]) -> None:
    for h in houses:
        adj: dict[int, set[int]] = {i: set() for i in range(len(h.rooms))}
        for d in h.doors:
            assert 0.9 - 1e-6 <= d.width <= 2.2 + 1e-6 and d.axis in ("x", "y")
            adj[d.a].add(d.b)
            adj[d.b].add(d.a)
        seen, todo = {0}, deque([0])
        while todo:
            for j in adj[todo.popleft()] - seen:
                seen.add(j)
                todo.append(j)
        assert seen == set(range(len(h.rooms))), f"house {h.seed}: rooms {set(adj) - seen} unreachable"


def test_doors_follow_home_adjacency(houses: list[House]) -> None:
    for h in houses:
        kinds = [r.kind for r in h.rooms]
        doors_of = {i: [d.b if d.a == i else d.a for d in h.doors if i in (d.a, d.b)]
                    for i in range(len(kinds))}
        for i, k in enumerate(kinds):
            nb = [kinds[j] for j in doors_of[i]]
            if k == "bathroom":                       # off a hallway or a bedroom, never a passage
                assert len(nb) == 1 and nb[0] in ("hallway", "bedroom"), (h.seed, nb)
            if k == "entrance":
                assert set(nb) <= {"living_room", "hallway"}, (h.seed, nb)
            if k == "bedroom":
                assert set(nb) <= {"hallway", "living_room", "bathroom"}, (h.seed, nb)
                assert sum(n != "bathroom" for n in nb) == 1 and nb.count("bathroom") <= 1, (h.seed, nb)
        if "dining_room" in kinds:                    # the kitchen is beside the dining room
            a, b = h.rooms[kinds.index("kitchen")].rect, h.rooms[kinds.index("dining_room")].rect
            gap_x = max(a[0] - b[2], b[0] - a[2])
            gap_y = max(a[1] - b[3], b[1] - a[3])
            assert max(gap_x, gap_y) == pytest.approx(0.1) and min(gap_x, gap_y) < -0.9, h.seed


def test_rooms_and_targets_reachable_on_raster(houses: list[House]) -> None:
    res = 0.05
    for h in houses[:25]:
        free, (x0, y0) = rasterize(h, res, AGENT_RADIUS + 0.02)
        _, labels = cv2.connectedComponents(free.astype(np.uint8), connectivity=4)
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        main = labels == sizes.argmax()
        for r in h.rooms:
            rx0, ry0, rx1, ry1 = r.rect
            i0, i1, j0, j1 = (int((v - o) / res) for v, o in ((ry0, y0), (ry1, y0), (rx0, x0), (rx1, x0)))
            sub = main[i0:i1, j0:j1]
            assert sub.mean() > 0.15, f"house {h.seed}: {r.kind} mostly cut off"
        # every target is within the success distance of the main free component
        ii, jj = np.nonzero(main)
        pts = np.stack([x0 + (jj + 0.5) * res, y0 + (ii + 0.5) * res], axis=1)
        for o in h.objects:
            if o.category in TARGET_CLASSES:
                cx, cy, hx, hy, yaw = o.footprint
                c, s = math.cos(yaw), math.sin(yaw)
                u = np.abs(c * (pts[:, 0] - cx) + s * (pts[:, 1] - cy)) - hx
                v = np.abs(-s * (pts[:, 0] - cx) + c * (pts[:, 1] - cy)) - hy
                dist = np.hypot(np.maximum(u, 0), np.maximum(v, 0))
                assert dist.min() < SUCCESS_DISTANCE * 0.8, f"house {h.seed}: {o.category} unreachable"


def test_navgrid_of_sim_core_reaches_every_class(houses: list[House]) -> None:
    grid_mod = pytest.importorskip("vlv.sim.grid")
    for h in houses[:3]:
        grid = grid_mod.NavGrid.from_house(h)
        x, y = grid.cell_to_world(*np.argwhere(grid.largest_component)[0])
        for c in range(len(TARGET_CLASSES)):
            assert math.isfinite(grid.distance_to_class(x, y, c)), f"house {h.seed}: class {c} unreachable"


# ---------------------------------------------------------------------------- walls
def test_walls_thick_and_outer_boundary_closed(houses: list[House]) -> None:
    for h in houses[:15]:
        # thickness: just outside every room side (away from doors) the wall is >= 0.1 m deep
        for i, r in enumerate(h.rooms):
            x0, y0, x1, y1 = r.rect
            doors = [d for d in h.doors if i in (d.a, d.b)]
            for t in np.linspace(0.15, 0.85, 5):
                for px, py, nx, ny in ((x0 + t * (x1 - x0), y0, 0, -1), (x0 + t * (x1 - x0), y1, 0, 1),
                                       (x0, y0 + t * (y1 - y0), -1, 0), (x1, y0 + t * (y1 - y0), 1, 0)):
                    near_door = any(abs(px - d.x) < d.width / 2 + 0.05 and abs(py - d.y) < 0.2 if ny else
                                    abs(py - d.y) < d.width / 2 + 0.05 and abs(px - d.x) < 0.2 for d in doors)
                    if near_door:
                        continue
                    for depth in (0.01, 0.05, 0.09):
                        assert in_wall(h, px + nx * depth, py + ny * depth), f"house {h.seed} room {i} gap"
        # closure: flood the outside on a wall raster; it must not reach any room
        res = 0.05
        bx0, by0, bx1, by1 = h.bounds
        shape = (int(math.ceil((by1 - by0) / res)) + 2, int(math.ceil((bx1 - bx0) / res)) + 2)
        walls = np.zeros(shape, np.uint8)
        for w in h.walls:
            pts = (corners(w.center[0], w.center[1], w.half_extents[0], w.half_extents[1], w.yaw)
                   - np.array([bx0 - res, by0 - res])) / res - 0.5
            cv2.fillPoly(walls, [np.round(pts).astype(np.int32)], 1)
        flood = walls.copy()
        cv2.floodFill(flood, None, (0, 0), 2)
        for r in h.rooms:
            cx, cy = (r.rect[0] + r.rect[2]) / 2, (r.rect[1] + r.rect[3]) / 2
            assert flood[int((cy - by0 + res) / res), int((cx - bx0 + res) / res)] == 0, f"{h.seed} leaks"
        assert all(w.half_extents[2] * 2 == pytest.approx(h.wall_height) for w in h.walls
                   if w.center[2] == pytest.approx(h.wall_height / 2))


def test_floors_cover_rooms(houses: list[House]) -> None:
    for h in houses[:10]:
        assert len(h.floors) >= len(h.rooms)
        for r in h.rooms:
            cx, cy = (r.rect[0] + r.rect[2]) / 2, (r.rect[1] + r.rect[3]) / 2
            assert any(abs(cx - f.center[0]) <= f.half_extents[0]
                       and abs(cy - f.center[1]) <= f.half_extents[1]
                       and f.center[2] + f.half_extents[2] == pytest.approx(0.0) for f in h.floors)


# ---------------------------------------------------------------------------- splits and errors
def test_split_seeds() -> None:
    seeds = {s: split_seeds(0, s) for s in SPLITS}
    assert {s: len(v) for s, v in seeds.items()} == {"train": 15, "test": 5, "video": 85, "external": 30}
    assert all(len(set(v)) == len(v) for v in seeds.values())
    assert not (set(seeds["train"]) & set(seeds["test"])) and not (set(seeds["video"]) & set(seeds["train"]))
    assert not (set(seeds["video"]) & set(seeds["test"]))
    assert split_seeds(0, "train") == seeds["train"]
    assert not set(split_seeds(1, "train")) & set(seeds["train"])
    # E_external (the detector's and the trunk's images) shares no house with any split an experiment
    # navigates, films or evaluates in, at any world seed
    for world in range(25):
        ext = set(split_seeds(world, "external"))
        for other in ("train", "test", "video"):
            assert not ext & set(split_seeds(world, other)), (world, other)
    hs = make_split(0, "test", 2, progress=False)
    assert [h.seed for h in hs] == seeds["test"][:2] and hs[0] == generate_house(seeds["test"][0])


def test_sim_config_reads_every_sim_key_and_gives_the_split() -> None:
    from tests.conftest import compose_cfg
    from vlv.sim.sim_config import SimConfig

    cfg = compose_cfg(["scale=tiny", "sim.style=v2", "sim.rooms=[4,6]", "sim.world_seed=3"])
    sim = SimConfig.of(cfg.sim)
    assert (sim.world_seed, sim.image_size, sim.rooms, sim.style) == (3, 32, (4, 6), "v2")
    assert sim.house_options() == {"n_rooms": (4, 6), "one_finish": 0.0, "style": "v2"}
    [h] = sim.split("test", 1, progress=False)
    assert h == make_split(3, "test", 1, progress=False, n_rooms=(4, 6), style="v2")[0]
    plain = {k: v for k, v in OmegaConf.to_container(cfg.sim, resolve=True).items() if k != "style"}
    with pytest.raises(KeyError, match="style"):
        SimConfig.of(plain)
    with pytest.raises(ValueError, match="sim.splits"):
        SimConfig.of(compose_cfg(["scale=tiny", "sim.splits.test=9"]).sim)


def test_bad_arguments_raise_named_errors() -> None:
    with pytest.raises(ValueError, match="seed"):
        generate_house(-1)
    with pytest.raises(ValueError, match="seed"):
        generate_house(1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_rooms"):
        generate_house(0, n_rooms=(3, 20))
    with pytest.raises(ValueError, match="sofa"):
        generate_house(0, require=("sofa",))
    with pytest.raises(ValueError, match="unknown split 'val'"):
        split_seeds(0, "val")
    with pytest.raises(ValueError, match="world_seed"):
        split_seeds(-2, "train")
    with pytest.raises(ValueError, match="n must be"):
        make_split(0, "test", 6)
    with pytest.raises(ValueError, match="n must be"):
        make_split(0, "test", -1)


def test_topdown_png(tmp_path) -> None:
    h = generate_house(2)
    path = save_topdown(h, tmp_path / "maps" / "h.png")
    img = cv2.imread(str(path))
    assert img is not None and img.shape[0] > 200 and img.shape[1] > 200
    free, origin = rasterize(h)
    traj = np.array([[r.rect[0] + 0.5, r.rect[1] + 0.5] for r in h.rooms])
    ax = draw_topdown(h, grid=free, grid_extent=(origin[0], origin[1], origin[0] + free.shape[1] * 0.05,
                                                 origin[1] + free.shape[0] * 0.05),
                      trajectory=traj, points=traj, values=np.arange(len(traj)))
    assert len(ax.patches) >= len(h.rooms) + len(h.walls) + len(h.objects)
    labels = {t.get_text() for t in ax.texts}
    assert {"bed", "toilet", "couch", "table"} <= labels
    draw_topdown(h, trajectory=[], points=np.zeros((0, 2)), values=np.zeros(0))   # empty layers are fine
    with pytest.raises(ValueError, match="trajectory"):
        draw_topdown(h, trajectory=np.arange(4.0))
    with pytest.raises(ValueError, match="values"):
        draw_topdown(h, points=traj, values=np.arange(2))
    with pytest.raises(ValueError, match="grid_extent"):
        draw_topdown(h, grid=free)


def test_generate_cli_prints_json_and_writes_maps(tmp_path, capsys) -> None:
    out = main(["--houses", "2", "--first", "4", "--maps", str(tmp_path)])
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert line == out and line["houses"] == 2 and line["mean_s"] < 1.0 and line["boxes_mean"] > 50
    assert sorted(p.name for p in tmp_path.iterdir()) == ["house_4.png", "house_5.png"]


def test_one_finish_keeps_the_layout_and_gives_every_room_the_same_floor_and_walls() -> None:
    for seed in (3, 11):
        plain, one = generate_house(seed), generate_house(seed, one_finish=1.0)
        assert generate_house(seed, one_finish=0.0) == plain           # the default stream is unchanged
        assert [(r.kind, r.rect) for r in one.rooms] == [(r.kind, r.rect) for r in plain.rooms]
        assert [(o.category, o.footprint) for o in one.objects] == [
            (o.category, o.footprint) for o in plain.objects]
        assert len({(r.floor_rgba, r.floor_texture) for r in one.rooms}) == 1
        assert len({(r.wall_rgba, r.wall_texture) for r in one.rooms}) == 1
        assert len({b.rgba for b in one.floors}) == 1
        assert len({(r.wall_rgba, r.wall_texture) for r in plain.rooms}) > 1   # a finish per room
    uniform = [len({r.wall_rgba for r in generate_house(s, one_finish=0.5).rooms}) == 1 for s in range(30)]
    assert 5 < sum(uniform) < 25                                       # about half the houses
    assert make_split(0, "test", 1, one_finish=1.0, progress=False)[0] == generate_house(
        split_seeds(0, "test")[0], one_finish=1.0)
    with pytest.raises(ValueError, match="one_finish must be a probability"):
        generate_house(0, one_finish=1.5)
