"""Fast marching planning (Sethian 1996) on an occupancy map with scikit-fmm, and action selection.

`fmm_distance` computes the geodesic distance (metres) from a set of source cells over a boolean
traversible grid (`inf` where unreachable). `DistanceField` wraps the result for one planning
window of an `OccupancyMap`; `choose_action` follows its gradient with the robot's discrete
actions: turn toward the lowest-distance cell a short lookahead away, forward when aligned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import skfmm

from vlv.nav.mapping import OccupancyMap
from vlv.sim.classes import FORWARD, FORWARD_M, LEFT, RIGHT, TURN_DEG

_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def fmm_distance(
    traversible: np.ndarray, sources: list[tuple[int, int]], dx: float, narrow: float | None = None
) -> np.ndarray:
    """Geodesic distance in metres from `sources` (cells, made traversible) over `traversible`.

    Cells that are not traversible or not connected to a source get `inf` (also beyond `narrow`
    metres when it is given, which makes the computation local and faster).
    """
    if traversible.ndim != 2:
        raise ValueError(f"fmm_distance: traversible must be 2-D, got shape {traversible.shape}")
    h, w = traversible.shape
    src = [(i, j) for i, j in sources if 0 <= i < h and 0 <= j < w]
    if not src:
        raise ValueError(f"fmm_distance: no source cell inside the {h} x {w} grid (sources={sources[:4]})")
    phi = np.ones((h, w), dtype=np.float64)
    mask = ~traversible.copy()
    for i, j in src:
        phi[i, j] = 0.0
        mask[i, j] = False
    kw = {} if narrow is None else {"narrow": float(narrow)}
    dist = skfmm.distance(np.ma.MaskedArray(phi, mask), dx=dx, **kw)
    out = np.ma.filled(dist.astype(np.float64), np.inf) if np.ma.isMaskedArray(dist) else dist
    out = np.where(mask, np.inf, out)
    for i, j in src:
        out[i, j] = 0.0
    return out


def descend(field: np.ndarray, start: tuple[int, int], max_cells: int = 100000) -> list[tuple[int, int]]:
    """Steepest-descent path over 8-neighbours from `start` to a zero of `field` (empty if unreachable)."""
    i, j = start
    if not np.isfinite(field[i, j]):
        return []
    path = [(i, j)]
    h, w = field.shape
    for _ in range(max_cells):
        if field[i, j] == 0.0:
            return path
        best, nxt = field[i, j], None
        for di, dj in _NEIGHBOURS:
            a, b = i + di, j + dj
            if 0 <= a < h and 0 <= b < w and field[a, b] < best:
                best, nxt = field[a, b], (a, b)
        if nxt is None:
            return path
        i, j = nxt
        path.append(nxt)
    return path


def path_length(path: list[tuple[int, int]], dx: float) -> float:
    """Length in metres of a cell path."""
    if len(path) < 2:
        return 0.0
    p = np.asarray(path, dtype=np.float64)
    return float(np.hypot(*np.diff(p, axis=0).T).sum() * dx)


@dataclass
class DistanceField:
    """A distance field over the window `(i0, j0, i1, j1)` (inclusive) of an occupancy map."""

    values: np.ndarray
    window: tuple[int, int, int, int]
    omap: OccupancyMap
    traversible: np.ndarray

    def local(self, x: float, y: float) -> tuple[int, int]:
        i, j = self.omap.world_to_cell(x, y)
        return i - self.window[0], j - self.window[1]

    def at(self, x: float, y: float) -> float:
        """Distance at a world point (`inf` outside the window or unreachable)."""
        a, b = self.local(x, y)
        h, w = self.values.shape
        if 0 <= a < h and 0 <= b < w:
            return float(self.values[a, b])
        return math.inf

    def free_at(self, x: float, y: float) -> bool:
        a, b = self.local(x, y)
        h, w = self.values.shape
        return bool(0 <= a < h and 0 <= b < w and self.traversible[a, b])


def planning_window(
    omap: OccupancyMap, points: list[tuple[float, float]], pad_m: float = 1.5
) -> tuple[int, int, int, int]:
    """The known part of the map plus `points`, padded by `pad_m`, clipped to the map."""
    i0, j0, i1, j1 = omap.known_bbox()
    if points and all(type(c) is float for p in points for c in p):
        # hundreds of direction points per rescore: one array conversion (python floats are doubles,
        # so the cells are those of the per-point conversion)
        ii, jj = omap.world_to_cell(np.array([p[0] for p in points]), np.array([p[1] for p in points]))
        i0, j0 = min(i0, int(ii.min())), min(j0, int(jj.min()))
        i1, j1 = max(i1, int(ii.max())), max(j1, int(jj.max()))
    else:
        for x, y in points:
            i, j = omap.world_to_cell(x, y)
            i0, j0, i1, j1 = min(i0, i), min(j0, j), max(i1, i), max(j1, j)
    pad = int(math.ceil(pad_m / omap.resolution))
    n = omap.n
    return max(i0 - pad, 0), max(j0 - pad, 0), min(i1 + pad, n - 1), min(j1 + pad, n - 1)


def traversible_with_escape(
    omap: OccupancyMap, window: tuple[int, int, int, int], radius: float, escape: tuple[float, float] | None
) -> np.ndarray:
    """Traversible cells of the window; cells near `escape` (the agent) that are not obstacles are freed,
    so an agent standing inside the dilation margin of a wall can still plan its way out."""
    trav = omap.traversible(radius, window)
    if escape is not None:
        i, j = omap.world_to_cell(*escape)
        i, j = i - window[0], j - window[1]
        r = int(math.ceil(radius / omap.resolution))
        h, w = trav.shape
        a0, a1, b0, b1 = max(i - r, 0), min(i + r + 1, h), max(j - r, 0), min(j + r + 1, w)
        if a0 < a1 and b0 < b1:
            ii, jj = np.mgrid[a0:a1, b0:b1]
            disc = (ii - i) ** 2 + (jj - j) ** 2 <= r * r
            obst = omap.obstacle[window[0] + a0 : window[0] + a1, window[1] + b0 : window[1] + b1]
            trav[a0:a1, b0:b1] |= disc & ~obst
    return trav


def distance_field(
    omap: OccupancyMap,
    source: tuple[float, float],
    extra: list[tuple[float, float]],
    radius: float,
    agent: tuple[float, float] | None,
    narrow: float | None = None,
) -> DistanceField:
    """FMM distance from the world point `source` over a window covering the map, `source` and `extra`
    (with `narrow`, only the part within `narrow` metres of the source: farther cells are `inf`)."""
    window = planning_window(omap, [source, *extra])
    i, j = omap.world_to_cell(*source)
    if narrow is not None:
        r = int(math.ceil(narrow / omap.resolution)) + 2
        w = window
        window = (max(w[0], i - r), max(w[1], j - r), min(w[2], i + r), min(w[3], j + r))
    trav = traversible_with_escape(omap, window, radius, agent)
    vals = fmm_distance(trav, [(i - window[0], j - window[1])], omap.resolution, narrow)
    return DistanceField(vals, window, omap, trav)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


_STEP_TS = np.linspace(0.05, FORWARD_M, 6)  # points checked along a forward step


def _cells(field: DistanceField, px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window-local cells of world points and whether each lies inside the window (array version of
    `DistanceField.local`: the same floor of the same double arithmetic)."""
    i, j = field.omap.world_to_cell(px, py)
    a, b = i - field.window[0], j - field.window[1]
    h, w = field.values.shape
    inside = (a >= 0) & (a < h) & (b >= 0) & (b < w)
    return np.where(inside, a, 0), np.where(inside, b, 0), inside


def choose_action(field: DistanceField, x: float, y: float, yaw: float, lookahead: float = 0.5) -> int:
    """One robot action that follows `field` (a distance-to-goal field) from pose (x, y, yaw).

    Each of the 12 reachable headings (yaw + k * 30 deg) is scored by the field's value one clear
    forward step along it; the agent moves forward when its own heading is best and turns toward
    the best one otherwise (the shorter way; ties favour the smaller turn). Scoring absolute
    headings from the same position keeps the choice stable while turning (no left-right dithering).
    When no step makes progress, it turns toward the lowest-distance cell within `lookahead` metres.
    """
    here = field.at(x, y)
    step = math.radians(TURN_DEG)
    n = int(round(360.0 / TURN_DEG))
    ks = list(range(-(n // 2) + 1, n // 2 + 1))  # -5..6: each heading once
    # math.cos/sin per heading (not np.cos): the same libm values the scalar formulation used
    cs = np.array([math.cos(yaw + k * step) for k in ks])
    sn = np.array([math.sin(yaw + k * step) for k in ks])
    # clear: all 6 points along the step on traversible cells of the window; score: the value at the step
    a, b, inside = _cells(field, x + _STEP_TS[None, :] * cs[:, None], y + _STEP_TS[None, :] * sn[:, None])
    clear = (inside & field.traversible[a, b]).all(axis=1)
    a, b, inside = _cells(field, x + FORWARD_M * cs, y + FORWARD_M * sn)
    v = np.where(inside, field.values[a, b], math.inf)
    best: tuple[float, int, int] | None = None
    for idx, k in enumerate(ks):
        if not clear[idx]:
            continue
        cand = (float(v[idx]), abs(k), -k)
        if best is None or cand < best:
            best = cand
    if best is not None and best[0] < here - 1e-3:
        k = -best[2]
        return FORWARD if k == 0 else (LEFT if k > 0 else RIGHT)
    # no heading makes progress: turn toward the best cell a short lookahead away
    ca, cb = field.local(x, y)
    vals = field.values
    h, w = vals.shape
    r = max(1, int(round(lookahead / field.omap.resolution)))
    a0, a1, b0, b1 = max(ca - r, 0), min(ca + r + 1, h), max(cb - r, 0), min(cb + r + 1, w)
    ii, jj = np.mgrid[a0:a1, b0:b1]
    sub = np.where((ii - ca) ** 2 + (jj - cb) ** 2 <= r * r, vals[a0:a1, b0:b1], np.inf)
    kk = int(np.argmin(sub))
    tx, ty = field.omap.cell_to_world(ii.ravel()[kk] + field.window[0], jj.ravel()[kk] + field.window[1])
    rel = _wrap(math.atan2(ty - y, tx - x) - yaw)
    return LEFT if rel >= 0 else RIGHT
