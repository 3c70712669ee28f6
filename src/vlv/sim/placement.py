"""Furniture placement inside one room (used by `vlv.sim.generate`).

Furniture is placed room by room as *groups* (a bed with its nightstands, a couch with its coffee
table, a dining table with its chairs, a desk with its chair): each group is tried at many spots
against a wall (or free in the room), scored (near a corner, facing the couch, ...), and accepted
only if it stays inside the room, clear of other obstacles and of a 0.75 m zone in front of every
door, and if the room's free space - obstacles grown by 0.15 m, more than the agent's 0.10 m
radius - still joins every door of the room, reaches every target object in it and keeps at
least MIN_FREE of the room's area.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import cv2
import numpy as np

from vlv.sim.classes import TARGET_CLASSES
from vlv.sim.floorplan import WALL_T
from vlv.sim.furniture import FLAT, make_object, sample_size
from vlv.sim.house import Door, SceneObject

GAP = 0.02          # between an object's back and the wall face
CLEAR = 0.15        # obstacles grown by this much for the connectivity check (agent radius + margin)
DOOR_CLEAR = 0.75   # depth of the obstacle-free zone in front of a door
REACH = 0.6         # a target must have connected free space within this distance
RES = 0.05
MIN_FREE = 0.22     # the free space joined to the doors keeps at least this share of the room
SIDES = ("S", "N", "W", "E")
SIDE_YAW = {"S": 0.0, "N": math.pi, "W": -math.pi / 2, "E": math.pi / 2}
OPPOSITE = {"S": "N", "N": "S", "W": "E", "E": "W"}
# A group member: (category, local x, local y, local yaw, width, depth); the group's back is local -y.
Member = tuple[str, float, float, float, float, float]


def _local_aabb(m: Member) -> tuple[float, float, float, float]:
    _, x, y, yaw, w, d = m
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    ex, ey = c * w / 2 + s * d / 2, s * w / 2 + c * d / 2
    return (x - ex, y - ey, x + ex, y + ey)


class RoomFurnisher:
    """Places furniture groups in one room (interior `rect`) with the checks of the module docstring."""

    def __init__(self, index: int, kind: str, rect: tuple[float, float, float, float], doors: list[Door],
                 rng: np.random.Generator) -> None:
        self.index, self.kind, self.rng = index, kind, rng
        self.x0, self.y0, self.x1, self.y1 = rect
        self.obstacles: list[tuple[float, float, float, float]] = []
        self.rugs: list[tuple[float, float, float, float]] = []
        self.objects: list[SceneObject] = []
        self.targets: list[tuple[float, float, float, float]] = []
        self.zones: list[tuple[float, float, float, float]] = []
        self.shape = (max(int(round((self.y1 - self.y0) / RES)), 1),
                      max(int(round((self.x1 - self.x0) / RES)), 1))
        self.mask = np.ones(self.shape, dtype=bool)
        k = int(math.ceil(CLEAR / RES))
        self.mask[k:-k, k:-k] = False
        self.seeds: list[tuple[int, int]] = []
        h = WALL_T / 2
        for d in doors:
            hw = d.width / 2 + 0.1
            if d.axis == "x":
                south = abs(d.y - (self.y0 - h)) < 1e-3
                y0, y1 = (self.y0, self.y0 + DOOR_CLEAR) if south else (self.y1 - DOOR_CLEAR, self.y1)
                self.zones.append((d.x - hw, y0, d.x + hw, y1))
                py = self.y0 + CLEAR + RES if south else self.y1 - CLEAR - RES
                self.seeds.append(self._cell(d.x, py))
            else:
                west = abs(d.x - (self.x0 - h)) < 1e-3
                x0, x1 = (self.x0, self.x0 + DOOR_CLEAR) if west else (self.x1 - DOOR_CLEAR, self.x1)
                self.zones.append((x0, d.y - hw, x1, d.y + hw))
                px = self.x0 + CLEAR + RES if west else self.x1 - CLEAR - RES
                self.seeds.append(self._cell(px, d.y))

    # ------------------------------------------------------------------ geometry
    def _cell(self, x: float, y: float) -> tuple[int, int]:
        i = min(max(int((y - self.y0) / RES), 0), self.shape[0] - 1)
        j = min(max(int((x - self.x0) / RES), 0), self.shape[1] - 1)
        return i, j

    def _paint(self, mask: np.ndarray, a: tuple[float, float, float, float], grow: float) -> None:
        j0 = max(int(math.floor((a[0] - grow - self.x0) / RES)), 0)
        j1 = min(int(math.ceil((a[2] + grow - self.x0) / RES)), self.shape[1])
        i0 = max(int(math.floor((a[1] - grow - self.y0) / RES)), 0)
        i1 = min(int(math.ceil((a[3] + grow - self.y0) / RES)), self.shape[0])
        mask[i0:i1, j0:j1] = True

    def wall_pose(self, side: str, s: float, w: float, d: float) -> tuple[float, float, float]:
        """Centre and yaw of a w x d object whose back touches wall `side`, at s metres along it."""
        if side == "S":
            return self.x0 + s, self.y0 + GAP + d / 2, SIDE_YAW[side]
        if side == "N":
            return self.x0 + s, self.y1 - GAP - d / 2, SIDE_YAW[side]
        if side == "W":
            return self.x0 + GAP + d / 2, self.y0 + s, SIDE_YAW[side]
        return self.x1 - GAP - d / 2, self.y0 + s, SIDE_YAW[side]

    def wall_length(self, side: str) -> float:
        return self.x1 - self.x0 if side in ("S", "N") else self.y1 - self.y0

    def world_poses(self, members: list[Member], cx: float, cy: float, yaw: float
               ) -> list[tuple[Member, float, float, float, tuple[float, float, float, float]]]:
        """Members placed with the group's bounding-box centre at (cx, cy), rotated by yaw."""
        boxes = [_local_aabb(m) for m in members]
        gx, gy = (min(b[0] for b in boxes) + max(b[2] for b in boxes)) / 2, (min(b[1] for b in boxes)
                                                                            + max(b[3] for b in boxes)) / 2
        c, s = math.cos(yaw), math.sin(yaw)
        out = []
        for m in members:
            lx, ly = m[1] - gx, m[2] - gy
            x, y, myaw = cx + c * lx - s * ly, cy + s * lx + c * ly, yaw + m[3]
            cc, ss = abs(math.cos(myaw)), abs(math.sin(myaw))
            ex, ey = cc * m[4] / 2 + ss * m[5] / 2, ss * m[4] / 2 + cc * m[5] / 2
            out.append((m, x, y, myaw, (x - ex, y - ey, x + ex, y + ey)))
        return out

    def fits(self, placed: list) -> bool:
        """Inside the room, obstacles clear of obstacles and door zones, rugs clear of rugs."""
        eps = 1e-6
        for m, _, _, _, a in placed:
            if a[0] < self.x0 - eps or a[1] < self.y0 - eps or a[2] > self.x1 + eps or a[3] > self.y1 + eps:
                return False
            others = self.rugs if m[0] in FLAT else self.obstacles + self.zones
            for o in others:
                if a[0] < o[2] - eps and a[2] > o[0] + eps and a[1] < o[3] - eps and a[3] > o[1] + eps:
                    return False
        solid = [p[4] for p in placed if p[0][0] not in FLAT]
        for i, a in enumerate(solid):
            for o in solid[i + 1:]:
                if a[0] < o[2] - eps and a[2] > o[0] + eps and a[1] < o[3] - eps and a[3] > o[1] + eps:
                    return False
        return True

    def connected(self, placed: list) -> tuple[bool, np.ndarray]:
        """Whether the room's free space still joins all doors and reaches every target; the new mask."""
        mask = self.mask.copy()
        for m, _, _, _, a in placed:
            if m[0] not in FLAT:
                self._paint(mask, a, CLEAR)
        _, labels = cv2.connectedComponents((~mask).astype(np.uint8), connectivity=4)
        ids = {int(labels[s]) for s in self.seeds}
        if 0 in ids or len(ids) != 1:
            return False, mask
        comp = labels == ids.pop()
        if comp.sum() < max(0.8 * (~mask).sum(), MIN_FREE * mask.size):
            return False, mask
        targets = self.targets + [p[4] for p in placed if p[0][0] in TARGET_CLASSES]
        for a in targets:
            win = np.zeros(self.shape, dtype=bool)
            self._paint(win, a, REACH)
            if not (comp & win).any():
                return False, mask
        return True, mask

    def commit(self, placed: list, mask: np.ndarray) -> list[SceneObject]:
        objs = []
        for m, x, y, yaw, a in placed:
            obj = make_object(m[0], self.index, self.rng, x, y, yaw, m[4], m[5])
            objs.append(obj)
            (self.rugs if m[0] in FLAT else self.obstacles).append(a)
            if m[0] in TARGET_CLASSES:
                self.targets.append(a)
        self.mask = mask
        self.objects += objs
        return objs

    # ------------------------------------------------------------------ placement
    def place(self, members: list[Member], where: str = "wall", sides: tuple[str, ...] = SIDES,
              score: Callable[[str, float, float, float], float] | None = None,
              tries: int = 6) -> list[SceneObject] | None:
        """Place a group against a wall (`where="wall"`) or free in the room (`"free"`); None if no spot."""
        boxes = [_local_aabb(m) for m in members]
        gw = max(b[2] for b in boxes) - min(b[0] for b in boxes)
        gd = max(b[3] for b in boxes) - min(b[1] for b in boxes)
        cands: list[tuple[str, float, float, float]] = []
        if where == "wall":
            for side in sides:
                length = self.wall_length(side)
                if gw > length - 0.01:
                    continue
                for s in np.unique(np.r_[np.arange(gw / 2 + 0.01, length - gw / 2 - 0.01, 0.1),
                                          gw / 2 + 0.01, length - gw / 2 - 0.01]):
                    cands.append((side, *self.wall_pose(side, float(s), gw, gd)))
        else:
            for yaw in (0.0, math.pi / 2):
                ex, ey = (gw / 2, gd / 2) if yaw == 0.0 else (gd / 2, gw / 2)
                for x in np.arange(self.x0 + ex, self.x1 - ex + 1e-9, 0.1):
                    for y in np.arange(self.y0 + ey, self.y1 - ey + 1e-9, 0.1):
                        cands.append(("F", float(x), float(y), yaw))
        if not cands:
            return None
        noise = self.rng.uniform(0.0, 0.3, len(cands))
        order = np.argsort([(score(*c) if score else 0.0) + n for c, n in zip(cands, noise, strict=True)])
        attempts = 0
        for k in order:
            side, cx, cy, yaw = cands[int(k)]
            placed = self.world_poses(members, cx, cy, yaw)
            if not self.fits(placed):
                continue
            ok, mask = self.connected(placed)
            if ok:
                return self.commit(placed, mask)
            attempts += 1
            if attempts >= tries:
                break
        return None

    def single(self, category: str, where: str = "wall", size: tuple[float, float] | None = None,
               **kw) -> SceneObject | None:
        w, d = size or sample_size(self.rng, category)
        got = self.place([(category, 0.0, 0.0, 0.0, w, d)], where, **kw)
        return got[0] if got else None

    # ------------------------------------------------------------------ scores
    def corner_score(self, side: str, cx: float, cy: float, yaw: float) -> float:
        """Distance from the spot to the nearest room corner (prefers corners)."""
        return min(math.hypot(cx - x, cy - y) for x in (self.x0, self.x1) for y in (self.y0, self.y1))

    def wall_centre_score(self, side: str, cx: float, cy: float, yaw: float) -> float:
        """Distance from the spot to the middle of its wall (prefers centred beds and couches)."""
        along = cx - self.x0 if side in ("S", "N") else cy - self.y0
        return 0.7 * abs(along - self.wall_length(side) / 2) if side in SIDES else 0.0

    def centre_score(self, side: str, cx: float, cy: float, yaw: float) -> float:
        return math.hypot(cx - (self.x0 + self.x1) / 2, cy - (self.y0 + self.y1) / 2)

    def near(self, x: float, y: float) -> Callable[[str, float, float, float], float]:
        return lambda side, cx, cy, yaw: math.hypot(cx - x, cy - y)


def side_of(f: RoomFurnisher, obj: SceneObject) -> str:
    """The wall an object placed against a wall has its back to (from its yaw)."""
    return min(SIDE_YAW, key=lambda s: abs(math.remainder(obj.footprint[4] - SIDE_YAW[s], 2 * math.pi)))
