"""Floor plans: a room programme, a rows-and-hallway layout, doors on shared walls, thick walls.

The layout is that of many single-storey homes: a band of public rooms (entrance, living room,
dining room, kitchen, the kitchen beside the dining room) along one side, a narrow hallway, and
a band of private rooms (bedrooms, bathrooms, office) off the hallway. The living room either
runs under the hallway or opens onto its end; private rooms that do not fit the private band
sit at the hallway's end of the public band; two bathrooms may share a column, the inner one
en-suite. The whole plan is then mirrored and rotated at random.

Rooms are first laid out as *cells*: rectangles on wall centre lines that tile the house (a
rectangle, or an L where one band is much shorter than the other).
A room's interior (`Room.rect`) is its cell shrunk by half a wall on every side. Doors follow a
minimum spanning tree over the room pairs homes connect (entrance-living, hallway-bedroom, ...),
plus a few extra openings between public rooms. Walls are per-room skins half a wall thick (so
each side shows its own room's colour) plus an exterior skin, with door openings cut out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from vlv.sim.house import RGBA, Box, Door
from vlv.sim.materials import object_colour

WALL_T = 0.1            # wall thickness, metres
DOOR_END_MARGIN = 0.12  # minimum wall left between a door and the corner of a room
MIN_DOOR = 0.9
ROOM_WIDTH: dict[str, tuple[float, float]] = {
    "bathroom": (1.8, 2.5), "bedroom": (2.9, 4.0), "office": (2.4, 3.3), "living_room": (4.2, 6.0),
    "dining_room": (3.0, 4.0), "kitchen": (2.6, 3.8), "entrance": (1.8, 2.5),
}
ROOM_MAX_WIDTH = {"bathroom": 3.0, "bedroom": 5.2, "office": 4.2, "living_room": 7.5,
                  "dining_room": 5.0, "kitchen": 5.0, "entrance": 3.2}
PRIVATE = ("bedroom", "bathroom", "office")
OPEN_PUBLIC = ("entrance", "living_room", "dining_room", "kitchen", "hallway")
# Room pairs a door may join, with a cost (lower = more typical). Pairs not listed get no door.
DOOR_COST: dict[tuple[str, str], float] = {
    ("entrance", "living_room"): 1.0, ("entrance", "hallway"): 1.0,
    ("dining_room", "living_room"): 1.0, ("dining_room", "kitchen"): 1.0,
    ("kitchen", "living_room"): 2.0, ("hallway", "living_room"): 1.0, ("bedroom", "hallway"): 1.0,
    ("bathroom", "hallway"): 1.0, ("hallway", "office"): 1.0, ("hallway", "kitchen"): 2.0,
    ("dining_room", "hallway"): 2.0, ("bathroom", "bedroom"): 2.2, ("bedroom", "living_room"): 3.0,
    ("living_room", "office"): 2.0, ("dining_room", "office"): 3.5,
}
OPEN_PLAN = (("dining_room", "living_room"), ("dining_room", "kitchen"), ("kitchen", "living_room"))

Rect = tuple[float, float, float, float]


@dataclass
class Plan:
    """Room kinds and their cells (wall centre-line rectangles tiling the house's footprint)."""

    kinds: list[str]
    cells: list[Rect]

    def interior(self, i: int) -> Rect:
        x0, y0, x1, y1 = self.cells[i]
        h = WALL_T / 2
        return (x0 + h, y0 + h, x1 - h, y1 - h)


def room_program(rng: np.random.Generator, n: int) -> list[str]:
    """The room kinds of an n-room house: always a living room, kitchen, bedroom and bathroom."""
    if not 4 <= n <= 14:
        raise ValueError(f"a house has 4 to 14 rooms, got n={n}")
    kinds = ["living_room", "kitchen", "bedroom", "bathroom"] + (["hallway"] if n >= 6 else [])
    caps = {"hallway": 1, "dining_room": 1, "entrance": 1, "bedroom": 4, "bathroom": 3, "office": 2}
    weights = {"hallway": 6.0, "dining_room": 3.0, "entrance": 2.0, "bedroom": 2.2, "bathroom": 1.6,
               "office": 1.0}
    while len(kinds) < n:
        cands = [k for k in caps if kinds.count(k) < caps[k]
                 and not (k == "bathroom" and kinds.count("bathroom") >= kinds.count("bedroom"))]
        p = np.array([weights[k] for k in cands])
        kinds.append(cands[int(rng.choice(len(cands), p=p / p.sum()))])
    return kinds


def _stretch(widths: list[float], maxima: list[float], total: float) -> list[float]:
    """Grow `widths` to sum to `total`, giving the slack in proportion to each room's headroom."""
    extra = total - sum(widths)
    if extra <= 1e-9:
        return list(widths)
    room = [max(m - w, 0.0) for w, m in zip(widths, maxima, strict=True)]
    share = room if sum(room) >= extra else widths
    s = sum(share)
    return [w + extra * r / s for w, r in zip(widths, share, strict=True)]


def layout(rng: np.random.Generator, kinds: list[str]) -> Plan:
    """Lay `kinds` out as cells: public band, hallway, private band; then mirror/rotate at random."""
    has_hall = "hallway" in kinds
    mode = ("under" if rng.uniform() < 0.55 else "end") if has_hall else "none"
    private = [k for k in kinds if k in PRIVATE]
    beds = [k for k in private if k == "bedroom"]
    baths = [k for k in private if k == "bathroom"]
    others = [k for k in private if k == "office"]
    # Columns are lists of kinds stacked bottom (public/hallway side) to top.
    row_a: list[list[str]] = [[k] for k in beds]
    stacked = len(baths) >= 2 and rng.uniform() < 0.4
    if stacked:
        baths = baths[2:]
        row_a.insert(int(rng.integers(0, len(row_a) + 1)), ["bathroom", "bathroom"])
    for k in baths + others:
        row_a.insert(int(rng.integers(0, len(row_a) + 1)), [k])
    dk = [k for k in ("dining_room", "kitchen") if k in kinds]
    if len(dk) == 2 and rng.uniform() < 0.25:
        dk.reverse()
    row_b: list[list[str]] = [["living_room"]] + [[k] for k in dk]
    tail: list[list[str]] = []
    if "entrance" in kinds:
        if has_hall and rng.uniform() < 0.35:
            tail = [["entrance"]]
        else:
            col = ["entrance"]
            spare = [c for c in row_a if len(c) == 1 and c[0] in ("bathroom", "office")]
            if spare and rng.uniform() < 0.5:
                row_a.remove(spare[0])
                col.append(spare[0][0])
            row_b.insert(0, col)

    def width(col: list[str]) -> float:
        return float(rng.uniform(*ROOM_WIDTH[col[0]]))

    wa = [width(c) for c in row_a]
    wb = [width(c) for c in row_b]
    wt = [width(c) for c in tail]
    # Move single private rooms from the private band to the public band while the house narrows.
    while has_hall and len(row_a) > 1:
        movable = [i for i in range(len(row_a) - 1, -1, -1) if len(row_a[i]) == 1]
        if not movable:
            break
        i = movable[0]
        now = max(sum(wb) + sum(wt), sum(wa))
        after = max(sum(wb) + sum(wt) + wa[i], sum(wa) - wa[i])
        if after >= now:
            break
        row_b.append(row_a.pop(i))
        wb.append(wa.pop(i))
    row_b += tail
    wb += wt
    span = max(sum(wb), sum(wa))
    # Each band grows towards the other's length as far as its rooms' maximum widths allow; a band
    # left shorter makes an L-shaped house.
    mb, ma = [ROOM_MAX_WIDTH[c[0]] for c in row_b], [ROOM_MAX_WIDTH[c[0]] for c in row_a]
    wb = _stretch(wb, mb, min(span, max(sum(mb), sum(wb))))
    wa = _stretch(wa, ma, min(span, max(sum(ma), sum(wa))))
    n_pre = row_b.index(["living_room"]) + 1 if mode == "end" else 0
    offset = sum(wb[:n_pre])
    da, db = float(rng.uniform(3.0, 4.2)), float(rng.uniform(3.8, 5.2))
    hw = float(rng.uniform(1.1, 1.4)) if has_hall else 0.0
    out_kinds: list[str] = []
    cells: list[Rect] = []

    def column(col: list[str], x0: float, x1: float, y0: float, y1: float) -> None:
        ys = [y0, y1] if len(col) == 1 else [y0, y0 + (y1 - y0) * float(rng.uniform(0.45, 0.58)), y1]
        for k, (ya, yb) in zip(col, zip(ys[:-1], ys[1:], strict=True), strict=True):
            out_kinds.append(k)
            cells.append((x0, ya, x1, yb))

    x = 0.0
    for i, (col, w) in enumerate(zip(row_b, wb, strict=True)):
        column(col, x, x + w, 0.0, db + hw if i < n_pre else db)
        x += w
    if has_hall:
        out_kinds.append("hallway")
        cells.append((offset, db, span, db + hw))
    x = 0.0
    for col, w in zip(row_a, wa, strict=True):
        column(col, x, x + w, db + hw, db + hw + da)
        x += w
    return Plan(out_kinds, _transform(rng, cells))


def _transform(rng: np.random.Generator, cells: list[Rect]) -> list[Rect]:
    """Mirror in x and/or y and maybe swap the axes; coordinates rounded to 0.1 mm."""
    W = max(c[2] for c in cells)
    D = max(c[3] for c in cells)
    fx, fy, swap = rng.uniform(size=3) < 0.5
    out = []
    for x0, y0, x1, y1 in cells:
        if fx:
            x0, x1 = W - x1, W - x0
        if fy:
            y0, y1 = D - y1, D - y0
        if swap:
            x0, y0, x1, y1 = y0, x0, y1, x1
        out.append((round(x0, 4), round(y0, 4), round(x1, 4), round(y1, 4)))
    return out


def shared_walls(plan: Plan) -> list[tuple[int, int, str, float, float, float]]:
    """Pairs of cells sharing a wall: (i, j, axis the wall runs along, line coordinate, lo, hi)."""
    out = []
    for i, a in enumerate(plan.cells):
        for j in range(i + 1, len(plan.cells)):
            b = plan.cells[j]
            for k, axis in ((0, "y"), (1, "x")):          # k: coordinate the wall line is fixed in
                lo, hi = max(a[1 - k], b[1 - k]), min(a[3 - k], b[3 - k])
                for line, other in ((a[k + 2], b[k]), (a[k], b[k + 2])):
                    if abs(line - other) < 1e-6 and hi - lo > 1e-6:
                        out.append((i, j, axis, line, lo, hi))
    return out


def place_doors(rng: np.random.Generator, plan: Plan) -> list[Door] | None:
    """Doors on a minimum spanning tree of allowed room pairs, plus a few extras; None if disconnected."""
    edges = []
    for i, j, axis, line, lo, hi in shared_walls(plan):
        cost = DOOR_COST.get(cast(tuple[str, str], tuple(sorted((plan.kinds[i], plan.kinds[j])))))
        usable = (lo + WALL_T / 2 + DOOR_END_MARGIN, hi - WALL_T / 2 - DOOR_END_MARGIN)
        if cost is not None and usable[1] - usable[0] >= MIN_DOOR:
            edges.append((cost + float(rng.uniform(0.0, 1.5)), i, j, axis, line, usable))
    edges.sort(key=lambda e: e[0])
    parent = list(range(len(plan.cells)))

    def find(u: int) -> int:
        while parent[u] != u:
            parent[u] = parent[parent[u]]
            u = parent[u]
        return u

    # Private rooms are never passages: a bathroom has one door, a bedroom or office one door to
    # a room other than its en-suite bathroom.
    outer = [0] * len(plan.cells)
    suites: set[int] = set()

    def passage(i: int, j: int) -> bool:
        ki, kj = plan.kinds[i], plan.kinds[j]
        if "bathroom" in (ki, kj):           # and a bedroom has at most one en-suite bathroom
            return outer[i if ki == "bathroom" else j] > 0 or i in suites or j in suites
        return any(plan.kinds[u] in PRIVATE and outer[u] > 0 for u in (i, j))

    chosen, rest = [], []
    for e in edges:
        ri, rj = find(e[1]), find(e[2])
        if ri != rj and not passage(e[1], e[2]):
            pair = (plan.kinds[e[1]], plan.kinds[e[2]])
            for u in (e[1], e[2]):
                if plan.kinds[u] == "bathroom" or "bathroom" not in pair:
                    outer[u] += 1
                elif plan.kinds[u] == "bedroom":
                    suites.add(u)
            parent[ri] = rj
            chosen.append(e)
        else:
            rest.append(e)
    if len({find(u) for u in range(len(plan.cells))}) > 1:
        return None
    linked = {(e[1], e[2]) for e in chosen}
    for e in rest:
        ka, kb = plan.kinds[e[1]], plan.kinds[e[2]]
        if ka in OPEN_PUBLIC and kb in OPEN_PUBLIC and (e[1], e[2]) not in linked and rng.uniform() < 0.35:
            chosen.append(e)
            linked.add((e[1], e[2]))
    doors = []
    for _, i, j, axis, line, (u0, u1) in chosen:
        avail = u1 - u0
        if tuple(sorted((plan.kinds[i], plan.kinds[j]))) in OPEN_PLAN and rng.uniform() < 0.4:
            w = min(float(rng.uniform(1.4, 2.2)), avail)
        else:
            w = min(float(rng.uniform(0.9, 1.1)), avail)
        c = float(rng.uniform(u0 + w / 2, u1 - w / 2))
        if rng.uniform() < 0.6:           # near one end of the wall, as most doors are
            c = u0 + w / 2 + float(rng.uniform(0.0, min(0.3, avail - w)))
            c = u0 + u1 - c if rng.uniform() < 0.5 else c
        x, y = (c, line) if axis == "x" else (line, c)
        doors.append(Door(i, j, round(x, 4), round(y, 4), round(w, 4), axis))
    return doors


def _subtract(lo: float, hi: float, holes: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The parts of [lo, hi] outside every hole, dropping slivers under 1 mm."""
    segs = [(lo, hi)]
    for h0, h1 in holes:
        nxt = []
        for s0, s1 in segs:
            if h1 <= s0 or h0 >= s1:
                nxt.append((s0, s1))
                continue
            if h0 > s0:
                nxt.append((s0, h0))
            if h1 < s1:
                nxt.append((h1, s1))
        segs = nxt
    return [(a, b) for a, b in segs if b - a > 1e-3]


def _slab(x0: float, y0: float, x1: float, y1: float, z0: float, z1: float, rgba: RGBA,
          texture: str | None = None) -> Box:
    return Box(((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), ((x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2),
               rgba, texture=texture)


def build_walls(plan: Plan, doors: list[Door], rgbas: list[RGBA], textures: list[str | None],
                height: float, exterior: RGBA) -> list[Box]:
    """Per-room wall skins (half a wall thick, the room's colour) and the outer skin, doors cut out."""
    h = WALL_T / 2
    eps = 1e-6
    walls = []
    for i, (x0, y0, x1, y1) in enumerate(plan.cells):
        mine = [d for d in doors if i in (d.a, d.b)]
        for side in ("S", "N", "W", "E"):
            if side in ("S", "N"):
                line, lo, hi = (y0 if side == "S" else y1), x0, x1
                holes = [(d.x - d.width / 2, d.x + d.width / 2) for d in mine
                         if d.axis == "x" and abs(d.y - line) < eps and lo < d.x < hi]
                band = (line, line + h) if side == "S" else (line - h, line)
                for a, b in _subtract(lo, hi, holes):
                    walls.append(_slab(a, band[0], b, band[1], 0.0, height, rgbas[i], textures[i]))
            else:
                line, lo, hi = (x0 if side == "W" else x1), y0 + h, y1 - h
                holes = [(d.y - d.width / 2, d.y + d.width / 2) for d in mine
                         if d.axis == "y" and abs(d.x - line) < eps and lo < d.y < hi]
                band = (line, line + h) if side == "W" else (line - h, line)
                for a, b in _subtract(lo, hi, holes):
                    walls.append(_slab(band[0], a, band[1], b, 0.0, height, rgbas[i], textures[i]))
    for i in range(len(plan.cells)):
        for axis, line, lo, hi, out in exterior_segments(plan, i):
            band = (line, line + h) if out > 0 else (line - h, line)
            if axis == "x":
                walls.append(_slab(lo - h, band[0], hi + h, band[1], 0.0, height, exterior))
            else:
                walls.append(_slab(band[0], lo - h, band[1], hi + h, 0.0, height, exterior))
    return walls


def exterior_segments(plan: Plan, i: int) -> list[tuple[str, float, float, float, int]]:
    """The outer walls of cell i: (axis the wall runs along, line, lo, hi, outward sign +1/-1)."""
    eps = 1e-6
    x0, y0, x1, y1 = plan.cells[i]
    out = []
    for axis, line, lo, hi, sign in (("x", y0, x0, x1, -1), ("x", y1, x0, x1, 1),
                                     ("y", x0, y0, y1, -1), ("y", x1, y0, y1, 1)):
        k = 1 if axis == "x" else 0                  # coordinate fixed along the wall line
        holes = []
        for j, c in enumerate(plan.cells):
            # a neighbour across this side has its opposite edge on the line
            if j != i and abs((c[k] if sign > 0 else c[k + 2]) - line) < eps:
                holes.append((c[1 - k], c[3 - k]))
        out += [(axis, line, a, b, sign) for a, b in _subtract(lo, hi, holes)]
    return out


def build_openings(rng: np.random.Generator, plan: Plan) -> list[Box]:
    """Windows on outer walls and a front door on the entrance (or living room): boxes set in the wall."""
    t = WALL_T / 2 + 0.015
    boxes = []
    front = "entrance" if "entrance" in plan.kinds else "living_room"
    front_done = False
    frame = object_colour(rng, rng.choice(["white", "wood", "dark"]))
    for i, kind in enumerate(plan.kinds):
        sides = exterior_segments(plan, i)
        rng.shuffle(sides)
        n_windows = 0
        for axis, line, lo, hi, _ in sides:
            lo, hi = lo + WALL_T / 2 + 0.3, hi - WALL_T / 2 - 0.3
            if kind == front and not front_done and hi - lo >= 1.0:
                w, z0, z1, rgba = float(rng.uniform(0.9, 1.0)), 0.0, 2.05, object_colour(rng, "wood")
                front_done = True
            elif n_windows < 2 and rng.uniform() < (0.5 if kind in ("bathroom", "hallway") else 0.8):
                small = kind in ("bathroom", "hallway", "entrance")
                w = float(rng.uniform(0.5, 0.8) if small else rng.uniform(0.9, 1.8))
                z0 = float(rng.uniform(1.3, 1.5) if small else rng.uniform(0.7, 1.0))
                z1, rgba = float(rng.uniform(2.0, 2.2)), object_colour(rng, "glass")
                n_windows += 1
            else:
                continue
            w = min(w, hi - lo)
            if w < 0.4:
                continue
            c = float(rng.uniform(lo + w / 2, hi - w / 2))
            for pad, extra, colour in ((0.05, -0.005, frame), (0.0, 0.0, rgba)):
                a, b = c - w / 2 - pad, c + w / 2 + pad
                zz0, zz1 = max(z0 - pad, 0.0), z1 + pad
                if axis == "x":
                    boxes.append(_slab(a, line - t - extra, b, line + t + extra, zz0, zz1, colour))
                else:
                    boxes.append(_slab(line - t - extra, a, line + t + extra, b, zz0, zz1, colour))
    return boxes


def build_floors(plan: Plan, rgbas: list[RGBA], textures: list[str | None]) -> list[Box]:
    """One floor slab per room covering its cell (top at z = 0)."""
    return [_slab(x0, y0, x1, y1, -0.05, 0.0, rgbas[i], textures[i])
            for i, (x0, y0, x1, y1) in enumerate(plan.cells)]


def make_plan(rng: np.random.Generator, n: int, max_tries: int = 50) -> tuple[Plan, list[Door]]:
    """A connected plan of n rooms and its doors (re-drawing the layout until doors connect all rooms)."""
    kinds = room_program(rng, n)
    for _ in range(max_tries):
        plan = layout(rng, list(kinds))
        doors = place_doors(rng, plan)
        if doors is not None:
            return plan, doors
    raise RuntimeError(f"no connected layout of {kinds} in {max_tries} tries")
