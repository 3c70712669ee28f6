"""A non-learned direction predictor from the house's layout: head for the nearest room whose
kind usually holds the target class.

It knows the floor plan (room rectangles, their kinds, the doors) and a class -> room-kind prior,
never where the probed house's instances are. The prior (`room_prior`) is the fraction of rooms of
each kind that hold at least one instance of the class, counted over *other* houses (the ceiling
uses E_video, disjoint from the probed E_train); a class's candidate kinds are those whose fraction
is at least `threshold` (0.5), or the single most likely kind when none reaches it. A house with
no room of those kinds (no dining room: its dining table stands in the kitchen) falls back to the
most likely kind among the rooms it has (the floor plan's kinds, still no instance positions).

Scoring the 12 views (`RoomGraphValueFunction`): the point `probe_m` (1 m) ahead of each view, as
the probe's own truth uses; a point off the navigable grid scores BLOCKED, below any real
distance (a camera's depth shows a blocked view). Otherwise a view scores minus the geodesic
distance from that point to the union of the candidate rooms' interiors, through the *layout
only*: rooms and door openings less walls, furniture ignored (`layout_free`), by fast marching.
Ties (several points already inside a candidate room, always the case once the agent stands in
one) are broken toward the centre of the candidate room nearest the point: in a candidate room the
predictor looks across it, toward where that room's furniture stands; it has no better guess
without seeing the room (the probe's records give its scores apart for poses outside one).

`blocked="layout"` checks the point ahead against walls only, not furniture: how much of the
score comes from knowing which views a piece of furniture blocks (the probe's truth counts a
direction whose point ahead is off the navigable grid as infinitely far).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import skfmm
import torch

from vlv.sim.classes import NUM_CLASSES, ROOM_TYPES, TARGET_CLASSES
from vlv.sim.grid import DOOR_DEPTH, rect_mask
from vlv.sim.house import House
from vlv.sim.room_maps import room_of_points

TIE_WEIGHT = 1e-3   # metres of room-centre distance per metre of geodesic: breaks ties only
BLOCKED = -100.0    # the score of a blocked view (finite, so that the probe's contrast stays finite)
UNREACHABLE = -50.0  # a free view from which no candidate room can be reached (or none exists)


def room_prior(houses: Sequence[House]) -> np.ndarray:
    """float (NUM_CLASSES, len(ROOM_TYPES)): the fraction of rooms of each kind holding class c
    (NaN for kinds absent from every house)."""
    holds = np.zeros((NUM_CLASSES, len(ROOM_TYPES)))
    rooms = np.zeros(len(ROOM_TYPES))
    for h in houses:
        present = np.zeros((len(h.rooms), NUM_CLASSES), dtype=bool)
        for o in h.objects:
            if o.category in TARGET_CLASSES:
                present[o.room, TARGET_CLASSES.index(o.category)] = True
        for i, room in enumerate(h.rooms):
            k = ROOM_TYPES.index(room.kind)
            rooms[k] += 1
            holds[:, k] += present[i]
    with np.errstate(invalid="ignore", divide="ignore"):
        return holds / rooms[None, :]


def candidate_kinds(prior: np.ndarray, threshold: float = 0.5) -> list[tuple[int, ...]]:
    """Per class, the ROOM_TYPES indices whose prior is >= threshold (else the argmax kind)."""
    out = []
    for c in range(prior.shape[0]):
        p = np.nan_to_num(prior[c], nan=0.0)
        kinds = tuple(int(k) for k in np.flatnonzero(p >= threshold))
        out.append(kinds or (int(np.argmax(p)),))
    return out


def _centred(rect: tuple[float, float, float, float]) -> tuple[float, float, float, float, float]:
    """An axis-aligned (x0, y0, x1, y1) as rect_mask's (cx, cy, hx, hy, yaw)."""
    x0, y0, x1, y1 = rect
    return (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2, 0.0


def layout_free(house: House, shape: tuple[int, int], origin: tuple[float, float], res: float) -> np.ndarray:
    """bool (H, W): cells inside a room or a door opening and outside every wall, furniture ignored."""
    inside = np.zeros(shape, dtype=bool)
    for room in house.rooms:
        inside |= rect_mask(shape, origin, res, _centred(room.rect))
    for d in house.doors:
        half = (d.width / 2, DOOR_DEPTH) if d.axis == "x" else (DOOR_DEPTH, d.width / 2)
        inside |= rect_mask(shape, origin, res, (d.x, d.y, *half, 0.0))
    for w in house.walls:
        inside &= ~rect_mask(shape, origin, res, (w.center[0], w.center[1], w.half_extents[0],
                                                  w.half_extents[1], w.yaw))
    return inside


class RoomGraphValueFunction:
    """Values of views from the floor plan and the class -> room-kind prior; see the module doc."""

    needs_poses = True
    views = 1

    def __init__(self, prior: np.ndarray, threshold: float = 0.5, probe_m: float = 1.0,
                 blocked: str = "navigable") -> None:
        if blocked not in ("navigable", "layout"):
            raise ValueError(f"blocked must be 'navigable' or 'layout', got {blocked!r}")
        self.prior = np.nan_to_num(np.asarray(prior, dtype=np.float64), nan=0.0)
        self.kinds = candidate_kinds(self.prior, threshold)
        self.probe_m = float(probe_m)
        self.blocked = blocked
        self.world: Any = None
        self._fields: dict[tuple[int, int], np.ndarray] = {}
        self._free: dict[int, np.ndarray] = {}

    def bind(self, world: Any) -> None:
        """Use this world's floor plan (and its navigable grid for blocked views)."""
        self.world = world

    def _rooms(self, c: int) -> list[int]:
        """The bound house's candidate rooms for class c (with the fallback of the module doc)."""
        kinds = [ROOM_TYPES.index(r.kind) for r in self.world.house.rooms]
        rooms = [i for i, k in enumerate(kinds) if k in self.kinds[c]]
        if rooms or not kinds:
            return rooms
        best = max(kinds, key=lambda k: self.prior[c, k])
        return [i for i, k in enumerate(kinds) if k == best] if self.prior[c, best] > 0 else []

    def free(self) -> np.ndarray:
        """The bound world's `layout_free` cells (cached)."""
        if id(self.world) not in self._free:
            g = self.world.grid
            self._free[id(self.world)] = layout_free(self.world.house, g.shape, g.origin, g.resolution)
        return self._free[id(self.world)]

    def _open(self, x: float, y: float) -> bool:
        """Whether the point ahead is open: navigable, or (blocked="layout") inside the layout."""
        g = self.world.grid
        if self.blocked == "navigable":
            return bool(g.is_navigable(x, y))
        i, j = g.world_to_cell(x, y)
        return g.in_bounds(i, j) and bool(self.free()[i, j])

    def field(self, c: int) -> np.ndarray:
        """Layout geodesic metres from every cell to the nearest candidate room of class c (cached)."""
        key = (id(self.world), c)
        if key not in self._fields:
            g, house = self.world.grid, self.world.house
            free = self.free()
            goal = np.zeros(g.shape, dtype=bool)
            for i in self._rooms(c):
                goal |= rect_mask(g.shape, g.origin, g.resolution, _centred(house.rooms[i].rect))
            goal &= free
            if not goal.any():
                f = np.full(g.shape, np.inf, dtype=np.float32)
            else:
                d = skfmm.distance(np.ma.MaskedArray(np.where(goal, -1.0, 1.0), ~free), dx=g.resolution)
                f = np.where(np.ma.getmaskarray(d), np.inf, np.maximum(np.ma.filled(d, np.inf), 0.0))
                f = f.astype(np.float32)
                f[goal] = 0.0
            self._fields[key] = f
        return self._fields[key]

    def score(self, x: float, y: float, yaw: float, c: int) -> float:
        """Minus the layout distance from the point probe_m ahead to a candidate room (tie-broken)."""
        g, house = self.world.grid, self.world.house
        px, py = x + self.probe_m * math.cos(yaw), y + self.probe_m * math.sin(yaw)
        if not self._open(px, py):
            return BLOCKED
        d = g.sample_field(self.field(c), px, py)
        rooms = self._rooms(c)
        if not rooms or not math.isfinite(d):
            return UNREACHABLE
        centres = np.asarray([[(r[0] + r[2]) / 2, (r[1] + r[3]) / 2]
                              for r in (house.rooms[i].rect for i in rooms)])
        here = int(room_of_points(house, np.array([[px, py]]))[0])
        if here in rooms:
            cx, cy = centres[rooms.index(here)]
        else:
            cx, cy = centres[int(np.argmin(np.hypot(centres[:, 0] - px, centres[:, 1] - py)))]
        return -(d + TIE_WEIGHT * math.hypot(cx - px, cy - py))

    def values(self, images: torch.Tensor, classes: torch.Tensor, poses: np.ndarray | None = None
               ) -> torch.Tensor:
        """(B,) scores of the views taken at `poses` (B, 3); the images are unused."""
        if poses is None or self.world is None:
            raise ValueError("RoomGraphValueFunction needs bind(world) and poses=(B, 3)")
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        cls = torch.as_tensor(classes).long().view(-1).tolist()
        return torch.tensor([self.score(float(x), float(y), float(t), int(c))
                             for (x, y, t), c in zip(poses, cls, strict=True)], dtype=torch.float64)

    def in_candidate_room(self, x: float, y: float, c: int) -> bool:
        """Whether (x, y) stands in a room of one of class c's candidate kinds."""
        return int(room_of_points(self.world.house, np.array([[x, y]]))[0]) in self._rooms(c)
