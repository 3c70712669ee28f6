"""The house generator's furniture (room priors, multi-part objects, footprints) and materials."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from tests.sim_geometry import corners, obb_overlap, part_points
from vlv.sim.classes import CONTEXT_CLASSES, TARGET_CLASSES
from vlv.sim.generate import generate_house
from vlv.sim.house import House
from vlv.sim.materials import TEXTURES, make_texture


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
