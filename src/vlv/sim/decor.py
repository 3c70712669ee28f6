"""The v2 house style: the room-typical fixtures, lamps and clutter that make a room recognisable.

In a real home one photograph names the room: a kitchen has a run of upper cabinets over its counters, a
tiled splash-back and a hood over the stove; a bathroom has tiled walls and a mirror over the basin; a
bedroom a headboard and lamps on the nightstands. The v1 houses have the furniture but not these. Here
they are added, each at a frequency of its own and none on every instance of its room type, so the type
stays a percept from several cues rather than a lookup:

- kitchen: upper cabinets over the counters (0.85), a hood over the stove (0.8), a tiled splash-back
  (0.75), a basin with a tap in a counter (0.9), things on the counters, a ceiling panel light (0.7);
- bathroom: tiled walls to 1.2 m or to the ceiling (0.8), a mirror over the basin (0.85), a towel
  on a rail (0.6), a ceiling panel light (0.7);
- bedroom: a headboard (0.75), a lamp on each nightstand (0.8), a picture over the bed (0.5), a
  pendant lamp (0.4);
- living room: a screen on the TV stand (0.9), wall shelves with books (0.45), pictures (0.7), wall
  lights (0.4);
- dining room: a pendant lamp over the table (0.85), things on the table (0.5), pictures (0.6);
- office: a monitor and a lamp on the desk (0.85), shelves with books over it (0.5), a whiteboard
  (0.3);
- hallway and entrance: pictures along the walls (0.6), coat hooks with coats (entrance 0.7,
  hallway 0.2), a mirror (0.4), a small ceiling light (0.5).

Fixtures are boxes rendered with the structure's segmentation id (like walls): they hang on walls above
the robot (upper cabinets from 1.45 m), lie flat on walls (tiles, pictures) or stand on furniture, so
none changes the occupancy grid, the navigable set or any target. Floor-standing extras (a sideboard in
dining rooms, a runner in hallways, a wardrobe in bedrooms) are furniture placed by the room's
furnisher after the v1 furniture. Every draw comes from a random stream of its own, so a v2 house has
the floor plan, finishes and furniture of the v1 house of the same seed, plus these.

Lighting by room type is given by the lamps' look only: pybullet's TinyRenderer has one light for the
whole scene.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from vlv.sim.house import RGBA, Box, House, Room, SceneObject
from vlv.sim.materials import FLOOR_FAMILIES, _sample_range, object_colour
from vlv.sim.placement import RoomFurnisher

STYLES = ("v1", "v2")
GAP = 0.005          # metres between a fixture's back and the wall face
UPPER_Z = 1.45       # upper cabinets start here: above the robot's camera (1.25 m)
Side = str           # "S", "N", "W", "E": the wall of the room's rect at y0, y1, x0, x1


def _top(obj: SceneObject) -> float:
    return max(b.center[2] + b.half_extents[2] for b in obj.parts)


def _wall_of(room: Room, obj: SceneObject) -> Side:
    """The wall an object stands nearest to (its back is against it when placed at a wall)."""
    x0, y0, x1, y1 = room.rect
    cx, cy = obj.footprint[:2]
    return min((("S", cy - y0), ("N", y1 - cy), ("W", cx - x0), ("E", x1 - cx)), key=lambda t: t[1])[0]


def _along(side: Side, x: float, y: float) -> float:
    return x if side in ("S", "N") else y


def _extent(obj: SceneObject, side: Side) -> tuple[float, float]:
    """The interval an object covers along a wall (from its footprint)."""
    cx, cy, hx, hy, yaw = obj.footprint
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    ex, ey = c * hx + s * hy, s * hx + c * hy
    return (cx - ex, cx + ex) if side in ("S", "N") else (cy - ey, cy + ey)


class Decorator:
    """Adds fixture boxes to one room of a house; `boxes` collects them."""

    def __init__(self, house: House, index: int, rng: np.random.Generator) -> None:
        self.house, self.index, self.rng = house, index, rng
        self.room = house.rooms[index]
        self.x0, self.y0, self.x1, self.y1 = self.room.rect
        self.height = house.wall_height
        self.objects = [o for o in house.objects if o.room == index]
        self.boxes: list[Box] = []

    def p(self, prob: float) -> bool:
        return bool(self.rng.uniform() < prob)

    def of(self, category: str) -> list[SceneObject]:
        return [o for o in self.objects if o.category == category]

    def free_runs(self, side: Side, margin: float = 0.15) -> list[tuple[float, float]]:
        """Intervals along wall `side` clear of its doors (by `margin`) and of tall furniture."""
        lo, hi = (self.x0, self.x1) if side in ("S", "N") else (self.y0, self.y1)
        holes = []
        for d in self.house.doors:
            if self.index not in (d.a, d.b):
                continue
            if d.axis == "x":
                on = side in ("S", "N") and abs(d.y - (self.y0 if side == "S" else self.y1)) < 0.2
            else:
                on = side in ("W", "E") and abs(d.x - (self.x0 if side == "W" else self.x1)) < 0.2
            if on:
                c = d.x if d.axis == "x" else d.y
                holes.append((c - d.width / 2 - margin, c + d.width / 2 + margin))
        for o in self.objects:
            if _top(o) > 1.3 and _wall_of(self.room, o) == side:
                holes.append(_extent(o, side))
        runs, at = [], lo + 0.1
        for a, b in sorted(holes):
            if a > at:
                runs.append((at, min(a, hi - 0.1)))
            at = max(at, b)
        if at < hi - 0.1:
            runs.append((at, hi - 0.1))
        return [(a, b) for a, b in runs if b - a > 0.3]

    def on_wall(self, side: Side, a: float, b: float, z0: float, z1: float, depth: float, rgba: RGBA,
                texture: str | None = None) -> None:
        """A box against wall `side` from a to b along it, z0 to z1 high, `depth` deep."""
        w, h = b - a, z1 - z0
        c = (a + b) / 2
        if side in ("S", "N"):
            y = self.y0 + GAP + depth / 2 if side == "S" else self.y1 - GAP - depth / 2
            self.boxes.append(Box((c, y, z0 + h / 2), (w / 2, depth / 2, h / 2), rgba, texture=texture))
        else:
            x = self.x0 + GAP + depth / 2 if side == "W" else self.x1 - GAP - depth / 2
            self.boxes.append(Box((x, c, z0 + h / 2), (depth / 2, w / 2, h / 2), rgba, texture=texture))

    def on_top(self, obj: SceneObject, lx: float, ly: float, w: float, d: float, h: float, rgba: RGBA,
               shape: str = "box", z: float | None = None) -> None:
        """A box (or cylinder of radius w/2) standing on `obj` at (lx, ly) in its own frame."""
        cx, cy, _, _, yaw = obj.footprint
        c, s = math.cos(yaw), math.sin(yaw)
        z0 = _top(obj) if z is None else z
        half = (w / 2, w / 2, h / 2) if shape == "cylinder" else (w / 2, d / 2, h / 2)
        self.boxes.append(Box((cx + c * lx - s * ly, cy + s * lx + c * ly, z0 + h / 2), half, rgba, yaw,
                              shape=shape))

    def ceiling(self, x: float, y: float, w: float, rgba: RGBA, drop: float = 0.0,
                shape: str = "box") -> None:
        """A light under the ceiling at (x, y); `drop` > 0 hangs it on a cord."""
        z1 = self.height - 0.01
        if drop > 0:
            self.boxes.append(Box((x, y, z1 - drop / 2), (0.008, 0.008, drop / 2), (0.1, 0.1, 0.1, 1.0)))
        h = 0.18 if drop > 0 else 0.04
        self.boxes.append(Box((x, y, z1 - drop - h / 2), (w / 2, w / 2, h / 2), rgba, shape=shape))

    def pictures(self, n: int) -> None:
        for _ in range(n):
            side = str(self.rng.choice(["S", "N", "W", "E"]))
            runs = self.free_runs(side)
            if not runs:
                continue
            a, b = runs[int(self.rng.integers(len(runs)))]
            w = min(float(self.rng.uniform(0.35, 0.9)), b - a - 0.1)
            if w < 0.25:
                continue
            s0 = float(self.rng.uniform(a, b - w))
            z0 = float(self.rng.uniform(1.35, 1.6))
            frame = object_colour(self.rng, str(self.rng.choice(["dark", "wood", "white"])))
            self.on_wall(side, s0, s0 + w, z0, z0 + w * float(self.rng.uniform(0.6, 1.0)), 0.025, frame)
            self.on_wall(side, s0 + 0.04, s0 + w - 0.04, z0 + 0.04, z0 + w * 0.6 - 0.04, 0.03,
                         object_colour(self.rng, "bright"))

    def shelves_with_books(self, side: Side, a: float, b: float, z0: float, rows: int = 2) -> None:
        board = object_colour(self.rng, str(self.rng.choice(["wood", "white"])))
        for r in range(rows):
            z = z0 + 0.38 * r
            self.on_wall(side, a, b, z, z + 0.025, 0.25, board)
            s = a + 0.03
            while s < b - 0.08:
                bw = float(self.rng.uniform(0.025, 0.06))
                bh = float(self.rng.uniform(0.18, 0.3))
                if self.p(0.8):
                    self.on_wall(side, s, s + bw, z + 0.025, z + 0.025 + bh, 0.18,
                                 object_colour(self.rng, str(self.rng.choice(["bright", "paint", "dark"]))))
                s += bw + 0.004
            # a gap now and then, as on real shelves
            if self.p(0.3):
                s += 0.15

    def clutter(self, obj: SceneObject, n: int) -> None:
        """`n` small things on `obj`'s top (bottles, jars, boxes, bowls) within its footprint."""
        hx, hy = obj.footprint[2], obj.footprint[3]
        for _ in range(n):
            w = float(self.rng.uniform(0.06, 0.2))
            lx = float(self.rng.uniform(-hx + w, hx - w)) if hx > w else 0.0
            ly = float(self.rng.uniform(-hy + w, hy - w)) if hy > w else 0.0
            shape = "cylinder" if self.p(0.5) else "box"
            d, h = w * float(self.rng.uniform(0.6, 1.2)), float(self.rng.uniform(0.05, 0.3))
            colour = object_colour(self.rng, str(self.rng.choice(["bright", "white", "metal", "glass"])))
            self.on_top(obj, lx, ly, w, d, h, colour, shape=shape)


def _lamp(dec: Decorator, obj: SceneObject) -> None:
    shade = object_colour(dec.rng, str(dec.rng.choice(["linen", "white", "fabric"])))
    dec.on_top(obj, 0.0, 0.0, 0.06, 0.06, 0.25, object_colour(dec.rng, "metal"), shape="cylinder")
    dec.on_top(obj, 0.0, 0.0, 0.26, 0.26, 0.2, shade, shape="cylinder", z=_top(obj) + 0.25)


def _kitchen(dec: Decorator) -> None:
    rng = dec.rng
    runs = dec.of("counter") + dec.of("stove")
    cab = object_colour(rng, str(rng.choice(["white", "wood", "paint", "dark"])))
    tile = _sample_range(rng, *FLOOR_FAMILIES["light_tiles"][1:])
    upper, splash = dec.p(0.85), dec.p(0.75)
    top_z = min(2.15, dec.height - 0.1)
    for obj in runs:
        side = _wall_of(dec.room, obj)
        a, b = _extent(obj, side)
        if obj.category == "stove" and dec.p(0.8):
            dec.on_wall(side, a + 0.05, b - 0.05, 1.6, 1.9, 0.45, object_colour(rng, "metal"))   # hood
        elif upper:
            dec.on_wall(side, a, b, UPPER_Z, top_z, 0.33, cab)
        if splash:
            dec.on_wall(side, a, b, 0.9, UPPER_Z, 0.012, tile, texture="tiles")
    counters = dec.of("counter")
    if counters and dec.p(0.9):
        c = counters[int(rng.integers(len(counters)))]
        dec.on_top(c, 0.0, 0.02, 0.5, 0.38, 0.012, object_colour(rng, "metal"))
        dec.on_top(c, 0.0, -c.footprint[3] + 0.08, 0.04, 0.04, 0.25, object_colour(rng, "metal"),
                   shape="cylinder")
    for c in counters:
        dec.clutter(c, int(rng.integers(0, 4)))
    if dec.p(0.7):
        x0, y0, x1, y1 = dec.room.rect
        dec.ceiling((x0 + x1) / 2, (y0 + y1) / 2, 0.6, (0.98, 0.98, 1.0, 1.0))


def _bathroom(dec: Decorator) -> None:
    rng = dec.rng
    if dec.p(0.8):
        tile = _sample_range(rng, *FLOOR_FAMILIES[str(rng.choice(["light_tiles", "marble"]))][1:])
        top = dec.height - 0.05 if dec.p(0.5) else 1.2
        for side in ("S", "N", "W", "E"):
            for a, b in dec.free_runs(side, margin=0.02):
                dec.on_wall(side, a - 0.1, b + 0.1, 0.0, top, 0.01, tile, texture="tiles")
    for sink in dec.of("sink"):
        if dec.p(0.85):
            side = _wall_of(dec.room, sink)
            a, b = _extent(sink, side)
            dec.on_wall(side, a - 0.05, b + 0.05, 1.15, 1.75, 0.02, (0.78, 0.84, 0.88, 1.0))   # mirror
    if dec.p(0.6):
        side = str(rng.choice(["S", "N", "W", "E"]))
        runs = dec.free_runs(side)
        if runs:
            a, b = runs[0]
            s = (a + b) / 2
            dec.on_wall(side, s - 0.3, s + 0.3, 1.3, 1.33, 0.07, object_colour(rng, "metal"))
            dec.on_wall(side, s - 0.25, s + 0.25, 0.75, 1.32, 0.05, object_colour(rng, "bright"))
    if dec.p(0.7):
        x0, y0, x1, y1 = dec.room.rect
        dec.ceiling((x0 + x1) / 2, (y0 + y1) / 2, 0.45, (0.98, 0.98, 1.0, 1.0))


def _bedroom(dec: Decorator) -> None:
    rng = dec.rng
    for bed in dec.of("bed"):
        side = _wall_of(dec.room, bed)
        a, b = _extent(bed, side)
        if dec.p(0.75):
            dec.on_wall(side, a - 0.03, b + 0.03, 0.35, float(rng.uniform(1.0, 1.3)), 0.07,
                        object_colour(rng, str(rng.choice(["fabric", "wood", "dark"]))))
        if dec.p(0.5):
            w = min(b - a - 0.2, float(rng.uniform(0.6, 1.1)))
            if w > 0.3:
                s = (a + b) / 2
                dec.on_wall(side, s - w / 2, s + w / 2, 1.4, 1.4 + w * 0.6, 0.03,
                            object_colour(rng, "bright"))
    for stand in dec.of("nightstand"):
        if dec.p(0.8):
            _lamp(dec, stand)
    if dec.p(0.4):
        x0, y0, x1, y1 = dec.room.rect
        dec.ceiling((x0 + x1) / 2, (y0 + y1) / 2, 0.4, object_colour(rng, "linen"), drop=0.35,
                    shape="cylinder")


def _living(dec: Decorator) -> None:
    rng = dec.rng
    for stand in dec.of("tv_stand"):
        if dec.p(0.9):
            w = min(2 * stand.footprint[2] - 0.1, float(rng.uniform(0.9, 1.4)))
            dec.on_top(stand, 0.0, -stand.footprint[3] + 0.1, w, 0.05, w * 0.58, (0.03, 0.03, 0.04, 1.0))
    if dec.p(0.45):
        side = str(rng.choice(["S", "N", "W", "E"]))
        runs = dec.free_runs(side)
        if runs:
            a, b = max(runs, key=lambda r: r[1] - r[0])
            w = min(b - a, float(rng.uniform(0.8, 1.6)))
            s = float(rng.uniform(a, b - w))
            dec.shelves_with_books(side, s, s + w, 1.35)
    if dec.p(0.7):
        dec.pictures(int(rng.integers(1, 3)))
    if dec.p(0.4):
        for side in ("S", "N", "W", "E")[: int(rng.integers(1, 3))]:
            for a, b in dec.free_runs(side)[:1]:
                s = (a + b) / 2
                dec.on_wall(side, s - 0.08, s + 0.08, 1.7, 1.9, 0.1, object_colour(rng, "linen"))


def _dining(dec: Decorator) -> None:
    rng = dec.rng
    for table in dec.of("dining_table"):
        if dec.p(0.85):
            dec.ceiling(table.footprint[0], table.footprint[1], float(rng.uniform(0.3, 0.55)),
                        object_colour(rng, str(rng.choice(["metal", "white", "dark", "linen"]))),
                        drop=float(rng.uniform(0.6, 0.9)), shape=str(rng.choice(["cylinder", "box"])))
        if dec.p(0.5):
            dec.clutter(table, int(rng.integers(1, 4)))
    if dec.p(0.6):
        dec.pictures(int(rng.integers(1, 3)))


def _office(dec: Decorator) -> None:
    rng = dec.rng
    for desk in dec.of("desk"):
        if dec.p(0.85):
            dec.on_top(desk, 0.0, -desk.footprint[3] + 0.15, 0.55, 0.04, 0.34, (0.04, 0.04, 0.05, 1.0))
            _lamp(dec, desk) if dec.p(0.5) else dec.clutter(desk, 2)
        if dec.p(0.5):
            side = _wall_of(dec.room, desk)
            a, b = _extent(desk, side)
            dec.shelves_with_books(side, a, b, 1.45, rows=1)
    if dec.p(0.3):
        side = str(rng.choice(["S", "N", "W", "E"]))
        for a, b in dec.free_runs(side)[:1]:
            w = min(b - a, 1.2)
            dec.on_wall(side, a, a + w, 1.0, 1.8, 0.02, (0.95, 0.95, 0.95, 1.0))


def _passage(dec: Decorator, hooks: float) -> None:
    rng = dec.rng
    if dec.p(0.6):
        dec.pictures(int(rng.integers(1, 4)))
    if dec.p(hooks):
        side = str(rng.choice(["S", "N", "W", "E"]))
        for a, b in dec.free_runs(side)[:1]:
            w = min(b - a, float(rng.uniform(0.6, 1.2)))
            dec.on_wall(side, a, a + w, 1.65, 1.7, 0.06, object_colour(rng, "wood"))
            s = a + 0.08
            while s < a + w - 0.15:
                dec.on_wall(side, s, s + 0.14, 0.95, 1.65, 0.09, object_colour(rng, "fabric"))
                s += float(rng.uniform(0.18, 0.3))
    if dec.p(0.4):
        side = str(rng.choice(["S", "N", "W", "E"]))
        for a, b in dec.free_runs(side)[-1:]:
            dec.on_wall(side, a, min(b, a + 0.5), 1.0, 1.8, 0.02, (0.78, 0.84, 0.88, 1.0))
    if dec.p(0.5):
        x0, y0, x1, y1 = dec.room.rect
        dec.ceiling((x0 + x1) / 2, (y0 + y1) / 2, 0.3, (0.98, 0.97, 0.92, 1.0), shape="cylinder")


DECORATE: dict[str, Callable[[Decorator], None]] = {
    "kitchen": _kitchen, "bathroom": _bathroom, "bedroom": _bedroom, "living_room": _living,
    "dining_room": _dining, "office": _office,
    "hallway": lambda d: _passage(d, hooks=0.2), "entrance": lambda d: _passage(d, hooks=0.7),
}


def more_furniture(f: RoomFurnisher) -> None:
    """The floor-standing extras of the v2 style, placed by the room's furnisher after its v1 furniture
    (its `rng` is the decor stream): a sideboard in dining rooms, a runner in hallways, a wardrobe in
    bedrooms that have none, a bookshelf in some living rooms."""
    rng = f.rng
    if f.kind == "dining_room" and rng.uniform() < 0.8:
        f.single("cabinet", size=(float(rng.uniform(1.2, 1.8)), float(rng.uniform(0.4, 0.5))))
    elif f.kind == "hallway" and not any(o.category == "rug" for o in f.objects) and rng.uniform() < 0.75:
        long_side = max(f.x1 - f.x0, f.y1 - f.y0)
        f.single("rug", where="free", score=f.centre_score,
                 size=(min(long_side * 0.7, 4.0), float(rng.uniform(0.6, 0.8))))
    elif f.kind == "bedroom" and not any(o.category == "wardrobe" for o in f.objects) and rng.uniform() < 0.6:
        f.single("wardrobe", score=f.corner_score)
    elif f.kind == "living_room" and rng.uniform() < 0.4:
        f.single("bookshelf")


def decorate(house: House, rng: np.random.Generator) -> list[Box]:
    """The fixture boxes of every room of `house` (the v2 style)."""
    boxes: list[Box] = []
    for i, room in enumerate(house.rooms):
        dec = Decorator(house, i, rng)
        DECORATE[room.kind](dec)
        boxes += dec.boxes
    return boxes
