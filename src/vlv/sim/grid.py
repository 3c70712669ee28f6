"""The navigable occupancy grid of a house and geodesic distances on it (scikit-fmm).

Conventions: cell `(i, j)` is row `i` (along +y) and column `j` (along +x); `origin = (x0, y0)` is the
world position of the lower-left corner of cell `(0, 0)`, so cell `(i, j)` has its centre at
`(x0 + (j + 0.5) * res, y0 + (i + 0.5) * res)`. Arrays are therefore upside down when shown as
images; draw them with `origin="lower"`.

A cell is *free* when its centre lies inside a room or a doorway and outside every wall and every
obstacle footprint; it is *navigable* when, in addition, the agent's disc of radius AGENT_RADIUS
centred there touches nothing occupied (free space eroded by the agent radius).

Success (THE definition used by episodes, the env and evaluation): the agent has reached class
`c` when its centre is within SUCCESS_DISTANCE = 1.0 m geodesic of the nearest instance's
footprint (`NavGrid.reached`).
"""

from __future__ import annotations

import math
from collections import OrderedDict

import cv2
import numpy as np
import skfmm

from vlv.sim.classes import AGENT_RADIUS, NUM_CLASSES, SUCCESS_DISTANCE, TARGET_CLASSES
from vlv.sim.house import House

DOOR_DEPTH = 0.3          # half-depth (metres) of the free rectangle cut through a wall at a door
_FIELD_CACHE = 32         # point distance fields kept per grid (LRU)
_SNAP_RADIUS = 0.3        # metres: a query point off the navigable set snaps to a cell this close


def rect_mask(shape: tuple[int, int], origin: tuple[float, float], res: float,
              rect: tuple[float, float, float, float, float]) -> np.ndarray:
    """Boolean (H, W) mask of the cells whose centre lies in the oriented rect `(cx, cy, hx, hy, yaw)`."""
    cx, cy, hx, hy, yaw = rect
    if hx < 0 or hy < 0:
        raise ValueError(f"rectangle half extents must be >= 0, got {(hx, hy)}")
    out = np.zeros(shape, dtype=bool)
    c, s = math.cos(yaw), math.sin(yaw)
    ex, ey = abs(c) * hx + abs(s) * hy, abs(s) * hx + abs(c) * hy   # axis-aligned half extents
    x0, y0 = origin
    j0 = max(int(math.floor((cx - ex - x0) / res)), 0)
    j1 = min(int(math.ceil((cx + ex - x0) / res)) + 1, shape[1])
    i0 = max(int(math.floor((cy - ey - y0) / res)), 0)
    i1 = min(int(math.ceil((cy + ey - y0) / res)) + 1, shape[0])
    if j0 >= j1 or i0 >= i1:
        return out
    xs = x0 + (np.arange(j0, j1) + 0.5) * res - cx
    ys = y0 + (np.arange(i0, i1) + 0.5) * res - cy
    dx, dy = np.meshgrid(xs, ys)
    u = c * dx + s * dy          # coordinates in the rectangle's own frame
    v = -s * dx + c * dy
    eps = 1e-9
    out[i0:i1, j0:j1] = (np.abs(u) <= hx + eps) & (np.abs(v) <= hy + eps)
    return out


def erode(free: np.ndarray, res: float, radius: float) -> np.ndarray:
    """Cells of `free` whose centre is at least `radius` metres from every non-free cell.

    The obstacle boundary lies about half a cell beyond the nearest non-free cell centre, so a
    cell is kept when (distance to the nearest non-free centre - res / 2) >= radius.
    """
    src = np.zeros((free.shape[0] + 2, free.shape[1] + 2), dtype=np.uint8)   # border = non-free
    src[1:-1, 1:-1] = free
    dist = cv2.distanceTransform(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
    return free & (dist * res - res / 2 >= radius - 1e-6)


class NavGrid:
    """A navigable occupancy grid with geodesic distance fields.

    Build one from a house with `NavGrid.from_house(house)`, or directly from a boolean array
    (`NavGrid(navigable, resolution, origin)`) for hand-made grids. `footprints[c]` holds the cells
    covered by the instances of target class `c` (empty when the class is absent); `blocked`
    (walls) limits how far the class fields may spread off the navigable set.
    """

    def __init__(self, navigable: np.ndarray, resolution: float = 0.05,
                 origin: tuple[float, float] = (0.0, 0.0),
                 footprints: dict[int, np.ndarray] | None = None,
                 blocked: np.ndarray | None = None, agent_radius: float = AGENT_RADIUS) -> None:
        navigable = np.asarray(navigable, dtype=bool)
        if navigable.ndim != 2 or navigable.size == 0:
            raise ValueError(f"navigable must be a non-empty 2-D array, got shape {navigable.shape}")
        if not resolution > 0:
            raise ValueError(f"resolution must be > 0 metres, got {resolution}")
        self.navigable = navigable
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]))
        self.agent_radius = float(agent_radius)
        self.footprints = {c: np.zeros_like(navigable) for c in range(NUM_CLASSES)}
        for c, m in (footprints or {}).items():
            if m.shape != navigable.shape:
                raise ValueError(f"footprint mask of class {c} has shape {m.shape}, "
                                 f"expected {navigable.shape}")
            self.footprints[int(c)] = m.astype(bool)
        self.blocked = np.zeros_like(navigable) if blocked is None else blocked.astype(bool)
        self.free = navigable  # pre-erosion free space (from_house sets it; equal to navigable otherwise)
        self._fields: OrderedDict[tuple[float, float], np.ndarray] = OrderedDict()
        self._class_fields: dict[int, np.ndarray] = {}
        self._largest: np.ndarray | None = None
        self._largest_cells: np.ndarray | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_house(cls, house: House, resolution: float = 0.05,
                   agent_radius: float = AGENT_RADIUS) -> NavGrid:
        """Rasterise `house`: free = (rooms + doorways) - walls - obstacle footprints, eroded by the agent."""
        if not resolution > 0:
            raise ValueError(f"grid resolution must be > 0 metres, got {resolution}")
        bx0, by0, bx1, by1 = house.bounds
        shape = (int(math.ceil((by1 - by0) / resolution)), int(math.ceil((bx1 - bx0) / resolution)))
        origin = (bx0, by0)
        inside = np.zeros(shape, dtype=bool)
        for room in house.rooms:
            x0, y0, x1, y1 = room.rect
            inside |= rect_mask(shape, origin, resolution,
                                ((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2, 0.0))
        for door in house.doors:
            if door.axis not in ("x", "y"):
                raise ValueError(f"door axis must be 'x' or 'y', got {door.axis!r}")
            hw = door.width / 2
            half = (hw, DOOR_DEPTH) if door.axis == "x" else (DOOR_DEPTH, hw)
            inside |= rect_mask(shape, origin, resolution, (door.x, door.y, *half, 0.0))
        walls = np.zeros(shape, dtype=bool)
        for w in house.walls:
            walls |= rect_mask(shape, origin, resolution,
                               (w.center[0], w.center[1], w.half_extents[0], w.half_extents[1], w.yaw))
        obstacles = np.zeros(shape, dtype=bool)
        footprints = {c: np.zeros(shape, dtype=bool) for c in range(NUM_CLASSES)}
        for obj in house.objects:
            m = rect_mask(shape, origin, resolution, obj.footprint)
            if obj.obstacle:
                obstacles |= m
            if obj.category in TARGET_CLASSES:
                footprints[TARGET_CLASSES.index(obj.category)] |= m
        free = inside & ~walls & ~obstacles
        grid = cls(erode(free, resolution, agent_radius), resolution, origin, footprints, walls, agent_radius)
        grid.free = free
        return grid

    # ------------------------------------------------------------------ coordinates
    @property
    def shape(self) -> tuple[int, int]:
        return self.navigable.shape  # type: ignore[return-value]

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """(row i, column j) of the cell containing world point (x, y) (may lie outside the grid)."""
        return (int(math.floor((y - self.origin[1]) / self.resolution + 1e-9)),
                int(math.floor((x - self.origin[0]) / self.resolution + 1e-9)))

    def cell_to_world(self, i: int, j: int) -> tuple[float, float]:
        """World (x, y) of the centre of cell (i, j)."""
        return (self.origin[0] + (j + 0.5) * self.resolution, self.origin[1] + (i + 0.5) * self.resolution)

    def in_bounds(self, i: int, j: int) -> bool:
        return 0 <= i < self.shape[0] and 0 <= j < self.shape[1]

    def is_navigable(self, x: float, y: float) -> bool:
        """Whether the agent's centre may be at (x, y)."""
        i, j = self.world_to_cell(x, y)
        return self.in_bounds(i, j) and bool(self.navigable[i, j])

    def _snap(self, x: float, y: float) -> tuple[int, int]:
        """The navigable cell of (x, y), or the nearest one within _SNAP_RADIUS; ValueError otherwise."""
        i, j = self.world_to_cell(x, y)
        if self.in_bounds(i, j) and self.navigable[i, j]:
            return i, j
        r = int(math.ceil(_SNAP_RADIUS / self.resolution))
        i0, i1 = max(i - r, 0), min(i + r + 1, self.shape[0])
        j0, j1 = max(j - r, 0), min(j + r + 1, self.shape[1])
        if i0 < i1 and j0 < j1:
            ii, jj = np.nonzero(self.navigable[i0:i1, j0:j1])
            if ii.size:
                k = int(np.argmin((ii + i0 - i) ** 2 + (jj + j0 - j) ** 2))
                return int(ii[k] + i0), int(jj[k] + j0)
        raise ValueError(f"point ({x:.3f}, {y:.3f}) is not within {_SNAP_RADIUS} m of navigable space")

    def sample_field(self, field: np.ndarray, x: float, y: float) -> float:
        """Bilinear value of a distance field at (x, y), using only finite neighbours (inf if none)."""
        fx = (x - self.origin[0]) / self.resolution - 0.5
        fy = (y - self.origin[1]) / self.resolution - 0.5
        j0, i0 = int(math.floor(fx)), int(math.floor(fy))
        tx, ty = fx - j0, fy - i0
        total, weight = 0.0, 0.0
        for di, dj, w in ((0, 0, (1 - tx) * (1 - ty)), (0, 1, tx * (1 - ty)),
                          (1, 0, (1 - tx) * ty), (1, 1, tx * ty)):
            i, j = i0 + di, j0 + dj
            if self.in_bounds(i, j) and w > 1e-12:
                v = float(field[i, j])
                if math.isfinite(v):
                    total += w * v
                    weight += w
        if weight <= 1e-9:
            i, j = self.world_to_cell(x, y)
            return float(field[i, j]) if self.in_bounds(i, j) else math.inf
        return total / weight

    # ------------------------------------------------------------------ geodesics
    def _fmm(self, phi: np.ndarray, free: np.ndarray, offset: float = 0.0) -> np.ndarray:
        """Fast marching from the zero contour of `phi` through `free`, plus `offset`, clamped at 0;
        float32 metres, inf where masked or unreachable."""
        d = skfmm.distance(np.ma.MaskedArray(phi, ~free), dx=self.resolution)
        out = np.ma.filled(d.astype(np.float64), np.inf)
        out = np.where(np.ma.getmaskarray(d), np.inf, np.maximum(out + offset, 0.0))
        return out.astype(np.float32)

    def distance_field(self, x: float, y: float) -> np.ndarray:
        """Geodesic metres from (x, y) to every cell, float32 (H, W); inf where unreachable or blocked.

        The zero set is a circle of 1.5 cells radius around the source, so fields are accurate to a
        fraction of a cell even next to it. A source off the navigable set snaps to the nearest
        navigable cell centre within 0.3 m (ValueError when there is none). Fields are cached (LRU)
        by source point; do not modify the returned array.
        """
        i, j = self._snap(x, y)
        if (i, j) != self.world_to_cell(x, y):
            x, y = self.cell_to_world(i, j)
        key = (round(x, 6), round(y, 6))
        if key in self._fields:
            self._fields.move_to_end(key)
            return self._fields[key]
        r0 = 1.5 * self.resolution   # not exactly one cell: avoids zero-contour ties at neighbours
        xs = self.origin[0] + (np.arange(self.shape[1]) + 0.5) * self.resolution - x
        ys = self.origin[1] + (np.arange(self.shape[0]) + 0.5) * self.resolution - y
        phi = np.hypot(xs[None, :], ys[:, None]) - r0
        field = self._fmm(phi, self.navigable, offset=r0)
        self._fields[key] = field
        if len(self._fields) > _FIELD_CACHE:
            self._fields.popitem(last=False)
        return field

    def geodesic(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        """Shortest navigable path length in metres from point a to point b (inf if disconnected)."""
        return self.sample_field(self.distance_field(a[0], a[1]), b[0], b[1])

    def class_distance(self, c: int) -> np.ndarray:
        """Geodesic metres from every cell to the nearest footprint of any instance of class c.

        The footprints are the zero set; the field spreads over the navigable cells plus each
        footprint dilated by the agent radius (less walls), so that it reaches the object from the
        navigable set. float32 (H, W), inf where unreachable or when the class is absent. Cached.
        """
        if not 0 <= int(c) < NUM_CLASSES:
            raise ValueError(f"target class index must be in [0, {NUM_CLASSES}), got {c}")
        c = int(c)
        if c in self._class_fields:
            return self._class_fields[c]
        fp = self.footprints[c]
        if not fp.any():
            field = np.full(self.shape, np.inf, dtype=np.float32)
        else:
            r = int(math.ceil((self.agent_radius + self.resolution) / self.resolution))
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
            near = cv2.dilate(fp.astype(np.uint8), kernel).astype(bool) & ~self.blocked
            free = self.navigable | near | fp
            phi = np.where(fp, -1.0, 1.0)
            field = self._fmm(phi, free)
            field[fp] = 0.0
        self._class_fields[c] = field
        return field

    def distance_to_class(self, x: float, y: float, c: int) -> float:
        """Geodesic metres from (x, y) to the nearest footprint of class c (inf if none is reachable)."""
        return self.sample_field(self.class_distance(c), x, y)

    def reached(self, x: float, y: float, c: int) -> bool:
        """Success: within SUCCESS_DISTANCE (1.0 m) geodesic of the nearest instance footprint of class c."""
        return self.distance_to_class(x, y, c) <= SUCCESS_DISTANCE

    # ------------------------------------------------------------------ sampling
    @property
    def largest_component(self) -> np.ndarray:
        """Boolean mask of the largest 8-connected component of the navigable cells."""
        if self._largest is None:
            n, labels, stats, _ = cv2.connectedComponentsWithStats(self.navigable.astype(np.uint8),
                                                                   connectivity=8)
            if n <= 1:
                raise ValueError("the grid has no navigable cell")
            best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
            self._largest = labels == best
        return self._largest

    def sample_navigable(self, rng: np.random.Generator) -> tuple[float, float]:
        """A uniformly random point (x, y) in the largest connected navigable component."""
        if self._largest_cells is None:
            self._largest_cells = np.argwhere(self.largest_component)
        i, j = self._largest_cells[int(rng.integers(len(self._largest_cells)))]
        x, y = self.cell_to_world(int(i), int(j))
        jx, jy = rng.uniform(-0.45, 0.45, size=2) * self.resolution
        return float(x + jx), float(y + jy)
