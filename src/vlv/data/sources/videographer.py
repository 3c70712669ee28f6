"""The videographer of the walkthrough videos: which rooms to show in which order, where to stand
in each, and the continuous camera track (walking, turning, pausing, panning, jitter) between them.

Pure geometry over a `House` and its `NavGrid`; `vlv.data.sources.walkthrough` renders the track to mp4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlv.sim.agent import wrap_angle
from vlv.sim.grid import NavGrid
from vlv.sim.house import House

# Showing order: public rooms first, then private ones.
ROOM_PRIORITY = {
    "entrance": 0,
    "living_room": 1,
    "dining_room": 2,
    "kitchen": 3,
    "hallway": 4,
    "office": 5,
    "bedroom": 6,
    "bathroom": 7,
}


@dataclass(frozen=True)
class Videographer:
    """How the person films: ranges are drawn per video (heights, hfov) or per segment (speeds)."""

    speed: tuple[float, float] = (0.5, 1.2)  # m/s walking
    height: tuple[float, float] = (1.4, 1.7)  # m camera height
    hfov: tuple[float, float] = (70.0, 100.0)  # degrees
    pitch_deg: tuple[float, float] = (-10.0, 0.0)  # base pitch (negative = down)
    pitch_jitter_deg: float = 2.0
    roll_jitter_deg: float = 1.5
    bob_m: float = 0.015
    turn_rate_deg: float = 100.0  # deg/s max while walking
    pan_rate_deg: tuple[float, float] = (20.0, 45.0)  # deg/s when showing a room
    pan_deg: tuple[float, float] = (60.0, 300.0)
    pause_s: tuple[float, float] = (0.5, 2.0)
    pause_prob: float = 0.6


def room_order(house: House) -> list[int]:
    """Rooms in showing order: depth-first over the door graph from the entrance (room 0 if none)."""
    n = len(house.rooms)
    adj: list[set[int]] = [set() for _ in range(n)]
    for d in house.doors:
        adj[d.a].add(d.b)
        adj[d.b].add(d.a)
    kinds = [r.kind for r in house.rooms]
    start = kinds.index("entrance") if "entrance" in kinds else 0
    order, seen = [], set()

    def visit(i: int) -> None:
        seen.add(i)
        order.append(i)
        for j in sorted(adj[i], key=lambda j: (ROOM_PRIORITY.get(kinds[j], 9), j)):
            if j not in seen:
                visit(j)

    visit(start)
    return order


def room_viewpoint(
    grid: NavGrid, rect: tuple[float, float, float, float], rng: np.random.Generator, tries: int = 60
) -> tuple[float, float] | None:
    """A navigable point of the largest component inside `rect`, near its centre (None if none)."""
    x0, y0, x1, y1 = rect
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    comp = grid.largest_component
    best, best_d = None, math.inf
    for k in range(tries):
        spread = 0.15 + 0.35 * k / tries
        x = cx + rng.uniform(-spread, spread) * (x1 - x0)
        y = cy + rng.uniform(-spread, spread) * (y1 - y0)
        i, j = grid.world_to_cell(x, y)
        if grid.in_bounds(i, j) and comp[i, j]:
            d = math.hypot(x - cx, y - cy)
            if d < best_d:
                best, best_d = (x, y), d
    return best


def _cell(grid: NavGrid, x: float, y: float) -> tuple[int, int]:
    """The navigable cell of (x, y), or the nearest navigable cell."""
    i, j = grid.world_to_cell(x, y)
    if grid.in_bounds(i, j) and grid.navigable[i, j]:
        return i, j
    ii, jj = np.nonzero(grid.navigable)
    k = int(np.argmin((ii - i) ** 2 + (jj - j) ** 2))
    return int(ii[k]), int(jj[k])


def comfort_field(grid: NavGrid, goal: tuple[int, int], clearance_m: float = 0.6) -> np.ndarray:
    """Travel time (s at 1 m/s) to the goal cell where walking is slower close to obstacles
    (speed = clearance / clearance_m, clipped to [0.15, 1]), so paths keep to the middle of
    corridors and rooms as people do; inf off the navigable set."""
    import cv2
    import skfmm

    nav = grid.navigable.astype(np.uint8)
    clearance = cv2.distanceTransform(np.pad(nav, 1), cv2.DIST_L2, 5)[1:-1, 1:-1] * grid.resolution
    speed = np.clip(clearance / clearance_m, 0.15, 1.0)
    phi = np.ones(grid.shape)
    phi[goal] = -1.0
    mask = ~grid.navigable
    t = skfmm.travel_time(np.ma.MaskedArray(phi, mask), np.ma.MaskedArray(speed, mask), dx=grid.resolution)
    out = np.ma.filled(t.astype(np.float64), np.inf)
    out[np.ma.getmaskarray(t)] = np.inf
    out[goal] = 0.0
    return out


def grid_path(
    grid: NavGrid, a: tuple[float, float], b: tuple[float, float], spacing: float = 0.1
) -> np.ndarray:
    """Comfortable path (N, 2) from a to b by steepest descent on b's `comfort_field`, smoothed and
    resampled every `spacing` metres; smoothing is undone wherever it would leave navigable space."""
    gi, gj = _cell(grid, *b)
    field = comfort_field(grid, (gi, gj))
    i, j = _cell(grid, *a)
    cells = [(i, j)]
    h, w = grid.shape
    for _ in range(h * w):
        if (i, j) == (gi, gj):
            break
        best, best_v = None, field[i, j]
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                ni, nj = i + di, j + dj
                if (di or dj) and 0 <= ni < h and 0 <= nj < w and field[ni, nj] < best_v:
                    best, best_v = (ni, nj), field[ni, nj]
        if best is None:
            break
        i, j = best
        cells.append(best)
    pts = np.array([a] + [grid.cell_to_world(*c) for c in cells[1:-1]] + [b], dtype=np.float64)
    if len(pts) >= 5:
        k = np.ones(7) / 7
        sm = np.stack([np.convolve(np.pad(pts[:, d], 3, mode="edge"), k, mode="valid") for d in (0, 1)], 1)
        ok = np.array([grid.is_navigable(x, y) for x, y in sm])
        pts = np.where(ok[:, None], sm, pts)
        pts[0], pts[-1] = a, b
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < 1e-6:
        return pts[:1]
    q = np.linspace(0.0, s[-1], max(int(math.ceil(s[-1] / spacing)), 1) + 1)
    return np.stack([np.interp(q, s, pts[:, 0]), np.interp(q, s, pts[:, 1])], 1)


class _Smooth:
    """Smooth random jitter: a sum of three sinusoids with random frequencies and phases."""

    def __init__(self, rng: np.random.Generator, amplitude: float):
        self.f = rng.uniform(0.1, 0.7, 3)
        self.ph = rng.uniform(0, 2 * math.pi, 3)
        self.a = amplitude / math.sqrt(3)

    def __call__(self, t: float) -> float:
        return float(self.a * np.sin(2 * math.pi * self.f * t + self.ph).sum())


def camera_track(
    grid: NavGrid,
    house: House,
    seconds: float,
    fps: float,
    rng: np.random.Generator,
    vg: Videographer = Videographer(),
) -> tuple[np.ndarray, float]:
    """Per-frame camera states (N, 6): x, y, yaw, height, pitch, roll (radians), and the hfov."""
    n = int(round(seconds * fps))
    dt = 1.0 / fps
    points = [room_viewpoint(grid, house.rooms[i].rect, rng) for i in room_order(house)]
    stops = [p for p in points if p is not None]
    if not stops:
        stops = [grid.sample_navigable(rng)]
    height0 = rng.uniform(*vg.height)
    pitch0 = math.radians(rng.uniform(*vg.pitch_deg))
    hfov = float(rng.uniform(*vg.hfov))
    jp, jr = _Smooth(rng, math.radians(vg.pitch_jitter_deg)), _Smooth(rng, math.radians(vg.roll_jitter_deg))
    x, y = stops[0]
    yaw = float(rng.uniform(-math.pi, math.pi))
    out = np.zeros((n, 6), np.float64)
    t = 0
    walked = 0.0

    def emit(moving: bool) -> None:
        nonlocal t
        if t < n:
            ts = t * dt
            bob = vg.bob_m * math.sin(2 * math.pi * 1.8 * walked / 0.7) if moving else 0.0
            out[t] = (x, y, wrap_angle(yaw), height0 + bob, pitch0 + jp(ts), jr(ts))
            t += 1

    def show_room() -> None:
        nonlocal yaw
        if rng.random() < vg.pause_prob:
            for _ in range(int(rng.uniform(*vg.pause_s) * fps)):
                emit(False)
        total = math.radians(rng.uniform(*vg.pan_deg)) * rng.choice([-1.0, 1.0])
        rate = math.radians(rng.uniform(*vg.pan_rate_deg))
        steps = max(int(abs(total) / rate * fps), 1)
        for _ in range(steps):
            yaw += total / steps
            emit(False)

    stop_i = 0
    show_room()
    while t < n:
        nxt = (stop_i + 1) % len(stops)
        # a single room: wander to random points of it
        target = grid.sample_navigable(rng) if len(stops) == 1 else stops[nxt]
        path = grid_path(grid, (x, y), target)
        s, speed = 0.0, rng.uniform(*vg.speed)
        seg_len = 0.1 * (len(path) - 1)
        max_turn = math.radians(vg.turn_rate_deg) * dt
        while t < n and s < seg_len:
            k = min(int((s + 0.6) / 0.1), len(path) - 1)
            want = math.atan2(path[k, 1] - y, path[k, 0] - x) if (path[k] != (x, y)).any() else yaw
            err = wrap_angle(want - yaw)
            yaw += float(np.clip(err, -max_turn, max_turn))
            factor = 0.2 if abs(err) > math.radians(60) else 1.0
            speed = float(np.clip(speed + rng.normal(0, 0.02), vg.speed[0], vg.speed[1]))
            s = min(s + speed * factor * dt, seg_len)
            f = s / 0.1
            i0 = min(int(f), len(path) - 2) if len(path) > 1 else 0
            a = f - i0
            p = path[i0] * (1 - a) + path[min(i0 + 1, len(path) - 1)] * a
            walked += math.hypot(p[0] - x, p[1] - y)
            x, y = float(p[0]), float(p[1])
            emit(True)
        stop_i = nxt
        show_room()
    return out, hfov
