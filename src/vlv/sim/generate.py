"""`generate_house(seed)`: a floor plan (floorplan.py), room materials (materials.py) and furniture
placed by room-type priors (shapes in furniture.py, placement checks in placement.py).

The priors are those of homes: toilets, sinks and a bathtub or shower in bathrooms; a bed with
nightstands in every bedroom; a couch facing a TV stand, a coffee table and a rug in living rooms;
a dining table with chairs in the dining room, or in the kitchen when the house has none; counters
on both sides of the stove and a fridge in kitchens; desks with chairs in offices (sometimes a couch).
Each room type also gets some optional context objects with its own probabilities.

`one_finish` is the probability that a house has one floor and one wall finish in every room
(materials.uniform_finish) instead of a finish per room. The choice and the finish come from a random
stream of their own, so layouts and furniture are those of the same seed with `one_finish=0`.

`style` picks the look: "v1" the houses above; "v2" the same houses with the room-typical fixtures,
lamps, clutter and floor-standing extras of `vlv.sim.decor`, drawn from a stream of their own.
"""

from __future__ import annotations

import math

import numpy as np

from vlv.sim.classes import TARGET_CLASSES
from vlv.sim.decor import STYLES, decorate, more_furniture
from vlv.sim.floorplan import build_floors, build_openings, build_walls, make_plan
from vlv.sim.furniture import sample_size
from vlv.sim.house import House, Room, SceneObject
from vlv.sim.materials import object_colour, sample_room_materials, uniform_finish
from vlv.sim.placement import OPPOSITE, SIDES, Member, RoomFurnisher, side_of
from vlv.sim.topdown import save_topdown

__all__ = ["generate_house", "furnish_room"]


def _along(f: RoomFurnisher, side: str, x: float, y: float) -> float:
    return x - f.x0 if side in ("S", "N") else y - f.y0


def _at(f: RoomFurnisher, side: str, s: float, category: str, w: float, d: float) -> SceneObject | None:
    """Place one object against `side` exactly at s metres along it, if it fits."""
    if s - w / 2 < 0.0 or s + w / 2 > f.wall_length(side):
        return None
    placed = f.world_poses([(category, 0.0, 0.0, 0.0, w, d)], *f.wall_pose(side, s, w, d))
    if not f.fits(placed):
        return None
    ok, mask = f.connected(placed)
    return f.commit(placed, mask)[0] if ok else None


def _rug(f: RoomFurnisher, w: float, d: float, at: tuple[float, float] | None = None) -> None:
    w, d = min(w, f.x1 - f.x0 - 0.3, f.y1 - f.y0 - 0.3), min(d, f.x1 - f.x0 - 0.3, f.y1 - f.y0 - 0.3)
    if w > 0.4 and d > 0.3:
        f.place([("rug", 0.0, 0.0, 0.0, w, d)], "free", score=f.near(*at) if at else f.centre_score)


def _chairs_around(rng: np.random.Generator, tw: float, td: float, ends: bool) -> list[Member]:
    cw, cd = sample_size(rng, "chair")
    per_side = max(1, min(4, int(tw / 0.6)))
    out: list[Member] = []
    for i in range(per_side):
        x = -tw / 2 + tw * (i + 0.5) / per_side
        for sy, yaw in ((-1, 0.0), (1, math.pi)):
            out.append(("chair", x + rng.uniform(-0.04, 0.04), sy * (td / 2 + 0.08 + cd / 2),
                        yaw + rng.uniform(-0.12, 0.12), cw, cd))
    if ends:
        for sx, yaw in ((-1, -math.pi / 2), (1, math.pi / 2)):
            out.append(("chair", sx * (tw / 2 + 0.08 + cd / 2), 0.0, yaw + rng.uniform(-0.1, 0.1), cw, cd))
    return out


def _dining(f: RoomFurnisher, big: bool) -> bool:
    """A dining table with chairs, free in the room; smaller tables and fewer chairs when space is short."""
    rng = f.rng
    tw, td = sample_size(rng, "dining_table")
    if not big:
        tw, td = min(tw, 1.3), min(td, 0.85)
    ends = big and rng.uniform() < 0.5
    for w, e in ((tw, ends), (tw, False), (min(tw, 1.1), False), (0.9, False)):
        table: Member = ("dining_table", 0.0, 0.0, 0.0, w, td)
        chairs = _chairs_around(rng, w, td, e)
        for group in ([table, *chairs], [table, *chairs[:2]], [table, chairs[0]]):
            score = f.centre_score if big else None
            if f.place(group, "free", score=score):
                if rng.uniform() < 0.3:
                    _rug(f, w + 1.2, td + 1.2, at=((f.objects[-1].footprint[0], f.objects[-1].footprint[1])))
                return True
    return False


def _desk(f: RoomFurnisher) -> bool:
    rng = f.rng
    dw, dd = sample_size(rng, "desk")
    cw, cd = sample_size(rng, "chair")
    chair: Member = ("chair", rng.uniform(-0.1, 0.1), dd / 2 + 0.06 + cd / 2,
                     math.pi + rng.uniform(-0.2, 0.2), cw, cd)
    return bool(f.place([("desk", 0.0, 0.0, 0.0, dw, dd), chair])
                or f.place([("desk", 0.0, 0.0, 0.0, 1.0, dd), chair]))


def _maybe(f: RoomFurnisher, p: float, category: str, corner: bool = False) -> None:
    if f.rng.uniform() < p:
        f.single(category, score=f.corner_score if corner else None)


def _bedroom(f: RoomFurnisher) -> None:
    rng = f.rng
    double = min(f.x1 - f.x0, f.y1 - f.y0) >= 3.0 and rng.uniform() < 0.75
    bw, bd = rng.uniform(1.4, 1.8) if double else rng.uniform(0.9, 1.2), rng.uniform(1.95, 2.15)
    bed: Member = ("bed", 0.0, 0.0, 0.0, bw, bd)
    stands: list[Member] = []
    if rng.uniform() < 0.85:
        nw, nd = sample_size(rng, "nightstand")
        sides = (-1, 1) if double and rng.uniform() < 0.8 else (int(rng.choice([-1, 1])),)
        stands = [("nightstand", s * (bw / 2 + 0.03 + nw / 2), -bd / 2 + nd / 2, 0.0, nw, nd) for s in sides]
    score = f.wall_centre_score if rng.uniform() < 0.7 else None
    for group in ([bed, *stands], [bed, *stands[:1]], [bed], [("bed", 0.0, 0.0, 0.0, 0.9, 1.95)]):
        if f.place(group, score=score):
            break
    _maybe(f, 0.7, "wardrobe", corner=True)
    if rng.uniform() < 0.3:
        _desk(f)
    _maybe(f, 0.3, "cabinet")
    _maybe(f, 0.15, "bookshelf")
    _maybe(f, 0.2, "chair", corner=True)
    _maybe(f, 0.25, "plant", corner=True)
    if rng.uniform() < 0.45:
        _rug(f, *sample_size(rng, "rug"))


def _living(f: RoomFurnisher) -> None:
    rng = f.rng
    cw, cd = sample_size(rng, "couch")
    couch: Member = ("couch", 0.0, 0.0, 0.0, cw, cd)
    table: list[Member] = []
    if rng.uniform() < 0.75:
        tw, td = sample_size(rng, "coffee_table")
        table = [("coffee_table", 0.0, cd / 2 + rng.uniform(0.38, 0.5) + td / 2, 0.0, min(tw, cw - 0.2), td)]
    got = None
    score = f.wall_centre_score if rng.uniform() < 0.6 else None
    for group in ([couch, *table], [couch], [("couch", 0.0, 0.0, 0.0, 1.5, cd)]):
        got = f.place(group, score=score)
        if got:
            break
    if got:
        c = got[0].footprint
        side = side_of(f, got[0])
        if rng.uniform() < 0.85:
            s0 = _along(f, side, c[0], c[1])
            f.single("tv_stand", sides=(OPPOSITE[side],),
                     score=lambda sd, x, y, yaw: abs(_along(f, sd, x, y) - s0))
        centre = got[-1].footprint[:2]
        if rng.uniform() < 0.6:
            _rug(f, cw + rng.uniform(0.2, 0.8), cd + rng.uniform(0.8, 1.4), at=((c[0] + centre[0]) / 2,
                                                                                  (c[1] + centre[1]) / 2))
        if rng.uniform() < 0.5:
            for _ in range(int(rng.integers(1, 3))):
                f.single("chair", score=f.near(*centre))
        if rng.uniform() < 0.25:                   # a second couch at a right angle, facing the table
            f.single("couch", size=(rng.uniform(1.4, 1.9), cd), score=f.near(*centre),
                     sides=tuple(s for s in SIDES if s not in (side, OPPOSITE[side])))
    big = (f.x1 - f.x0) * (f.y1 - f.y0) > 24.0
    _maybe(f, 0.7 if big else 0.45, "bookshelf")
    _maybe(f, 0.5 if big else 0.3, "cabinet")
    _maybe(f, 0.6, "plant", corner=True)
    _maybe(f, 0.6 if big else 0.3, "plant", corner=True)
    if rng.uniform() < 0.1:
        _desk(f)


def _kitchen(f: RoomFurnisher, has_dining_room: bool) -> None:
    rng = f.rng
    stove = f.single("stove")
    if stove is not None:
        side = side_of(f, stove)
        sx, sy, sw = stove.footprint[0], stove.footprint[1], 2 * stove.footprint[2]
        s0 = _along(f, side, sx, sy)
        for direction in (-1, 1):
            for cw in np.arange(rng.uniform(1.2, 2.6), 0.55, -0.3):
                if _at(f, side, s0 + direction * (sw / 2 + cw / 2 + 0.005), "counter", float(cw), 0.6):
                    break
        if not any(o.category == "counter" for o in f.objects):
            f.single("counter", size=(rng.uniform(0.8, 1.6), 0.6))
        if rng.uniform() < 0.5:
            adj = [s for s in SIDES if s not in (side, OPPOSITE[side])]
            f.single("counter", size=(rng.uniform(0.9, 1.8), 0.6), sides=tuple(adj), score=f.corner_score)
    f.single("fridge", score=f.corner_score)
    if not has_dining_room or rng.uniform() < 0.15:
        _dining(f, big=False)
    _maybe(f, 0.2, "cabinet")
    _maybe(f, 0.2, "plant", corner=True)


def _bathroom(f: RoomFurnisher) -> None:
    rng = f.rng
    toilet = f.single("toilet") or f.single("toilet", size=(0.38, 0.62))
    if toilet is not None:
        f.single("sink", score=f.near(toilet.footprint[0], toilet.footprint[1]))
    else:
        f.single("sink")
    if max(f.x1 - f.x0, f.y1 - f.y0) >= 2.2 and rng.uniform() < 0.6:
        if f.single("bathtub", score=f.corner_score) is None:
            f.single("shower", score=f.corner_score)
    elif rng.uniform() < 0.8:
        f.single("shower", score=f.corner_score)
    _maybe(f, 0.2, "cabinet")
    _maybe(f, 0.15, "plant", corner=True)
    if rng.uniform() < 0.4:
        _rug(f, rng.uniform(0.5, 0.8), rng.uniform(0.4, 0.6))


def _office(f: RoomFurnisher) -> None:
    rng = f.rng
    _desk(f)
    _maybe(f, 0.8, "bookshelf")
    if rng.uniform() < 0.3:
        f.single("couch", size=(rng.uniform(1.4, 1.9), rng.uniform(0.8, 0.9)))
    _maybe(f, 0.4, "cabinet")
    _maybe(f, 0.4, "plant", corner=True)
    _maybe(f, 0.2, "chair", corner=True)
    if rng.uniform() < 0.3:
        _rug(f, *sample_size(rng, "rug"))


def _entrance(f: RoomFurnisher) -> None:
    rng = f.rng
    if rng.uniform() < 0.7:                      # a shoe cabinet, else a coat wardrobe
        f.single("cabinet", size=(rng.uniform(0.6, 1.2), rng.uniform(0.3, 0.4)))
    else:
        f.single("wardrobe", size=(rng.uniform(0.8, 1.2), rng.uniform(0.5, 0.6)), score=f.corner_score)
    _maybe(f, 0.5, "plant", corner=True)
    _maybe(f, 0.15, "chair")
    if rng.uniform() < 0.6:
        _rug(f, rng.uniform(0.8, 1.4), rng.uniform(0.5, 0.9))


def _hallway(f: RoomFurnisher) -> None:
    rng = f.rng
    long_side = max(f.x1 - f.x0, f.y1 - f.y0)
    if rng.uniform() < 0.4:
        _rug(f, min(long_side * rng.uniform(0.3, 0.6), 3.0), rng.uniform(0.6, 0.8))
    _maybe(f, 0.3, "plant", corner=True)
    if rng.uniform() < 0.3:
        f.single("cabinet", size=(rng.uniform(0.6, 1.2), rng.uniform(0.3, 0.36)))


def furnish_room(f: RoomFurnisher, kinds: list[str]) -> None:
    """Furnish one room by the priors of its type (`kinds` are all the house's room types)."""
    if f.kind == "bedroom":
        _bedroom(f)
    elif f.kind == "living_room":
        _living(f)
    elif f.kind == "dining_room":
        _dining(f, big=True)
        _maybe(f, 0.6, "cabinet")
        _maybe(f, 0.4, "plant", corner=True)
        _maybe(f, 0.15, "bookshelf")
    elif f.kind == "kitchen":
        _kitchen(f, "dining_room" in kinds)
    elif f.kind == "bathroom":
        _bathroom(f)
    elif f.kind == "office":
        _office(f)
    elif f.kind == "entrance":
        _entrance(f)
    elif f.kind == "hallway":
        _hallway(f)
    else:
        raise ValueError(f"unknown room type {f.kind!r}")


def generate_house(seed: int, n_rooms: tuple[int, ...] = (5, 12),
                   require: tuple[str, ...] = TARGET_CLASSES, max_tries: int = 20,
                   one_finish: float = 0.0, style: str = "v1") -> House:
    """A procedural house determined by `seed` (and `one_finish`, `style`) alone.

    It has n_rooms[0] to n_rooms[1] rooms (drawn uniformly) and at least one instance of every class
    in `require`; layouts that miss one are redrawn (up to `max_tries`) from the same random stream.
    With probability `one_finish` every room has the same floor and wall finish. `style` is one of
    `vlv.sim.decor.STYLES` (module docstring).
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if (len(n_rooms) != 2 or not all(isinstance(n, (int, np.integer)) for n in n_rooms)
            or not 4 <= n_rooms[0] <= n_rooms[1] <= 14):
        raise ValueError(f"n_rooms must be (min, max) with 4 <= min <= max <= 14, got {n_rooms!r}")
    unknown = [c for c in require if c not in TARGET_CLASSES]
    if unknown:
        raise ValueError(f"require holds unknown classes {unknown}; expected a subset of {TARGET_CLASSES}")
    if isinstance(one_finish, bool) or not 0.0 <= float(one_finish) <= 1.0:
        raise ValueError(f"one_finish must be a probability in [0, 1], got {one_finish!r}")
    if style not in STYLES:
        raise ValueError(f"unknown house style {style!r}; expected one of {STYLES}")
    decor_rng = np.random.default_rng(np.random.SeedSequence([int(seed), 3]))     # own stream
    finish_rng = np.random.default_rng(np.random.SeedSequence([int(seed), 1]))   # own stream
    uniform = float(one_finish) > 0.0 and finish_rng.uniform() < float(one_finish)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    n = int(rng.integers(n_rooms[0], n_rooms[1] + 1))
    height = round(float(rng.uniform(2.5, 2.8)), 3)
    for _ in range(max_tries):
        plan, doors = make_plan(rng, n)
        mats = sample_room_materials(rng, plan.kinds)     # drawn either way: the stream stays the same
        if uniform:
            mats = uniform_finish(np.random.default_rng(np.random.SeedSequence([int(seed), 2])), plan.kinds)
        rooms = [Room(k, plan.interior(i), m[1], m[4], m[2], m[5])
                 for i, (k, m) in enumerate(zip(plan.kinds, mats, strict=True))]
        walls = build_walls(plan, doors, [m[4] for m in mats], [m[5] for m in mats], height,
                            object_colour(rng, rng.choice(["white", "paint"])))
        walls += build_openings(rng, plan)
        floors = build_floors(plan, [m[1] for m in mats], [m[2] for m in mats])
        objects: list[SceneObject] = []
        for i, room in enumerate(rooms):
            f = RoomFurnisher(i, room.kind, room.rect, [d for d in doors if i in (d.a, d.b)], rng)
            furnish_room(f, plan.kinds)
            if style == "v2":                      # extras from the decor stream: the main one stays
                f.rng = decor_rng
                more_furniture(f)
                f.rng = rng
            objects += f.objects
        if all(any(o.category == c for o in objects) for c in require):
            house = House(int(seed), rooms, doors, walls, floors, objects, wall_height=height)
            if style == "v2":
                house.fixtures = decorate(house, decor_rng)
            return house
    raise RuntimeError(f"house {seed}: no layout with every class of {require} in {max_tries} tries")


def main(argv: list[str] | None = None) -> dict:
    """`python -m vlv.sim.generate [--houses N] [--first S] [--maps DIR]`: time the generator.

    Prints one JSON line (seconds per house, rooms, objects, primitives) and writes top-down maps.
    """
    import argparse
    import json
    import time

    from tqdm import tqdm

    ap = argparse.ArgumentParser(prog="python -m vlv.sim.generate", description=main.__doc__)
    ap.add_argument("--houses", type=int, default=20)
    ap.add_argument("--first", type=int, default=0, help="first seed")
    ap.add_argument("--maps", default=None, help="folder for top-down PNG maps")
    args = ap.parse_args(argv)
    times, rooms, objects, boxes = [], [], [], []
    for seed in tqdm(range(args.first, args.first + args.houses), desc="houses"):
        t = time.perf_counter()
        h = generate_house(seed)
        times.append(time.perf_counter() - t)
        rooms.append(len(h.rooms))
        objects.append(len(h.objects))
        boxes.append(len(h.walls) + len(h.floors) + sum(len(o.parts) for o in h.objects))
        if args.maps:
            save_topdown(h, f"{args.maps}/house_{seed}.png")
    out = {"bench": "sim.generate", "houses": args.houses, "mean_s": round(float(np.mean(times)), 4),
           "max_s": round(float(np.max(times)), 4), "rooms_mean": round(float(np.mean(rooms)), 2),
           "objects_mean": round(float(np.mean(objects)), 1), "boxes_mean": round(float(np.mean(boxes)), 1),
           "boxes_max": int(np.max(boxes))}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
