"""The house generator: determinism, floor plans, reachability, walls, furniture priors, materials, splits."""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import sys
import time
from collections import Counter, deque

import cv2
import numpy as np
import pytest

from vlv.sim.classes import AGENT_RADIUS, CONTEXT_CLASSES, SUCCESS_DISTANCE, TARGET_CLASSES
from vlv.sim.generate import generate_house, main
from vlv.sim.house import Box, House
from vlv.sim.materials import TEXTURES, make_texture
from vlv.sim.splits import SPLITS, make_split, split_seeds
from vlv.sim.topdown import draw_topdown, rasterize, save_topdown

N_HOUSES = 50


@pytest.fixture(scope="module")
def houses() -> list[House]:
    return [generate_house(s) for s in range(N_HOUSES)]


# ---------------------------------------------------------------------------- helpers
def corners(cx: float, cy: float, hx: float, hy: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])


def obb_overlap(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Separating-axis test of two convex quads; True when they overlap by more than `tol` metres."""
    for poly in (a, b):
        for k in range(4):
            edge = poly[(k + 1) % 4] - poly[k]
            axis = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            pa, pb = a @ axis, b @ axis
            if pa.max() - tol <= pb.min() or pb.max() - tol <= pa.min():
                return False
    return True


def part_points(p: Box) -> np.ndarray:
    """Corner points of a part's 2D outline (a cylinder as its 8-point bounding octagon's square)."""
    if p.shape == "cylinder":
        r = p.half_extents[0]
        return corners(p.center[0], p.center[1], r, r, 0.0)
    return corners(p.center[0], p.center[1], p.half_extents[0], p.half_extents[1], p.yaw)


def in_wall(house: House, x: float, y: float) -> bool:
    for w in house.walls:
        if abs(x - w.center[0]) <= w.half_extents[0] + 1e-9 \
                and abs(y - w.center[1]) <= w.half_extents[1] + 1e-9:
            return True
    return False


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


# ---------------------------------------------------------------------------- furniture
def test_priors(houses: list[House]) -> None:
    where: dict[str, Counter] = {}
    for h in houses:
        for c in TARGET_CLASSES:
            assert h.instances(c), f"house {h.seed} has no {c}"
        for o in h.objects:
            where.setdefault(o.category, Counter())[h.rooms[o.room].kind] += 1
    total = {c: sum(v.values()) for c, v in where.items()}
    assert where["toilet"]["bathroom"] / total["toilet"] >= 0.95
    assert where["bed"]["bedroom"] == total["bed"]
    assert where["dining_table"]["dining_room"] + where["dining_table"]["kitchen"] == total["dining_table"]
    assert (where["couch"]["living_room"] + where["couch"]["office"]) == total["couch"]
    assert where["couch"]["living_room"] / total["couch"] >= 0.8
    assert where["chair"]["dining_room"] + where["chair"]["kitchen"] > 0.5 * total["chair"]
    for c, room in (("sink", "bathroom"), ("nightstand", "bedroom"), ("stove", "kitchen"),
                    ("fridge", "kitchen"), ("counter", "kitchen"), ("tv_stand", "living_room"),
                    ("bathtub", "bathroom")):
        assert where[c][room] == total[c], c
    context = [c for c in where if c in CONTEXT_CLASSES]
    assert len(context) >= 12


def test_tv_faces_couch(houses: list[House]) -> None:
    n = 0
    for h in houses:
        for tv in h.instances("tv_stand"):
            couches = [o for o in h.instances("couch") if o.room == tv.room]
            # the TV's front (local +y) points at a couch of its room
            fx, fy = -math.sin(tv.footprint[4]), math.cos(tv.footprint[4])
            best = max(((c.footprint[0] - tv.footprint[0]) * fx + (c.footprint[1] - tv.footprint[1]) * fy)
                       for c in couches)
            assert best > 1.0
            n += 1
    assert n >= 0.6 * len(houses)


def test_objects_multi_part_and_shapes_differ(houses: list[House]) -> None:
    sig: dict[str, set] = {}
    for h in houses[:10]:
        for o in h.objects:
            assert len(o.parts) >= 2
            if o.category in TARGET_CLASSES:
                assert len(o.parts) >= 3
            sig.setdefault(o.category, set()).add((len(o.parts), sum(p.shape == "cylinder" for p in o.parts)))
    assert all(n >= 6 for n, _ in sig["chair"])                     # seat + 4 legs + back
    assert all(cyl >= 2 for _, cyl in sig["toilet"])                # round bowl and seat
    assert all(n >= 5 for n, _ in sig["bed"]) and all(n >= 6 for n, _ in sig["couch"])
    assert not (sig["bed"] & sig["couch"]) or not (sig["toilet"] & sig["chair"])
    # a bed's headboard rises above its mattress
    bed = houses[0].instances("bed")[0]
    tops = sorted(p.center[2] + p.half_extents[2] for p in bed.parts)
    assert tops[-1] > tops[0] + 0.3


def test_footprints_cover_parts_and_stay_clear(houses: list[House]) -> None:
    for h in houses[:20]:
        obst = [o for o in h.objects if o.obstacle]
        for o in h.objects:
            cx, cy, hx, hy, yaw = o.footprint
            c, s = math.cos(yaw), math.sin(yaw)
            for p in o.parts:
                q = part_points(p) - np.array([cx, cy])
                u, v = q @ np.array([c, s]), q @ np.array([-s, c])
                assert np.all(np.abs(u) <= hx + 0.01) and np.all(np.abs(v) <= hy + 0.01), (h.seed, o.category)
            x0, y0, x1, y1 = h.rooms[o.room].rect                   # inside its room: clear of walls
            pts = corners(*o.footprint)
            assert pts[:, 0].min() >= x0 - 0.01 and pts[:, 0].max() <= x1 + 0.01
            assert pts[:, 1].min() >= y0 - 0.01 and pts[:, 1].max() <= y1 + 0.01
        for i, a in enumerate(obst):
            for b in obst[i + 1:]:
                assert not obb_overlap(corners(*a.footprint), corners(*b.footprint), 0.01), \
                    f"house {h.seed}: {a.category} overlaps {b.category}"
        for d in h.doors:                                            # 0.6 m clear on both sides of doors
            hx, hy = (d.width / 2, 0.6 + 0.05) if d.axis == "x" else (0.65, d.width / 2)
            zone = corners(d.x, d.y, hx, hy, 0.0)
            for o in obst:
                assert not obb_overlap(zone, corners(*o.footprint), 0.01), f"{h.seed}: {o.category} at door"
    rugs = [o for h in houses for o in h.instances("rug")]
    assert rugs and not any(r.obstacle for r in rugs)


# ---------------------------------------------------------------------------- materials
def test_colours_vary_and_room_families_overlap(houses: list[House]) -> None:
    for c in TARGET_CLASSES:
        cols = np.array([o.parts[0].rgba[:3] for h in houses for o in h.instances(c)])
        assert len({tuple(x) for x in cols}) > 10 and cols.std(axis=0).max() > 0.05, c
    floors: dict[str, list] = {}
    for h in houses:
        for r in h.rooms:
            floors.setdefault(r.kind, []).append(r.floor_rgba[:3])
    for kind, cols in floors.items():
        cols = np.array(cols)
        assert cols.std(axis=0).max() > 0.03, kind
        others = np.array([c for k, v in floors.items() if k != kind for c in v])
        d = np.linalg.norm(cols[:, None, :] - others[None, :, :], axis=2).min(axis=1)
        assert np.mean(d < 0.08) > 0.3, f"{kind} floors are told apart by colour alone"
    tex = {k: Counter(r.floor_texture for h in houses for r in h.rooms if r.kind == k) for k in floors}
    assert len(tex["bathroom"]) >= 2 and set(tex["bathroom"]) & set(tex["kitchen"])
    assert set(tex["bedroom"]) & set(tex["living_room"])


def test_make_texture() -> None:
    for name in TEXTURES:
        img = make_texture(name, (0.6, 0.4, 0.2, 1.0), seed=3, size=32)
        assert img.shape == (32, 32, 3) and img.dtype == np.uint8
        assert np.array_equal(img, make_texture(name, (0.6, 0.4, 0.2, 1.0), seed=3, size=32))
        assert np.abs(img.reshape(-1, 3).mean(0) - np.array([153, 102, 51])).max() < 30, name
    for name in ("wood", "tiles", "carpet", "marble"):
        img = make_texture(name, (0.5, 0.5, 0.5), seed=0)
        assert img.std() > 3 and not np.array_equal(img, make_texture(name, (0.5, 0.5, 0.5), seed=1))
    with pytest.raises(ValueError, match="unknown texture 'brick'"):
        make_texture("brick", (0.5, 0.5, 0.5), 0)
    with pytest.raises(ValueError, match="rgba"):
        make_texture("wood", (2.0, 0.5, 0.5), 0)
    textures = {b.texture for h in [generate_house(1)] for b in h.walls + h.floors if b.texture}
    assert textures <= set(TEXTURES) and len(textures) >= 2


# ---------------------------------------------------------------------------- splits and errors
def test_split_seeds() -> None:
    seeds = {s: split_seeds(0, s) for s in SPLITS}
    assert {s: len(v) for s, v in seeds.items()} == {"train": 15, "test": 5, "video": 85}
    assert all(len(set(v)) == len(v) for v in seeds.values())
    assert not (set(seeds["train"]) & set(seeds["test"])) and not (set(seeds["video"]) & set(seeds["train"]))
    assert not (set(seeds["video"]) & set(seeds["test"]))
    assert split_seeds(0, "train") == seeds["train"]
    assert not set(split_seeds(1, "train")) & set(seeds["train"])
    hs = make_split(0, "test", 2, progress=False)
    assert [h.seed for h in hs] == seeds["test"][:2] and hs[0] == generate_house(seeds["test"][0])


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
