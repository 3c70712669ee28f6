"""Occupancy mapping from depth, FMM planning against a graph search, and action selection."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from vlv.nav.mapping import OccupancyMap, backproject
from vlv.nav.planner import choose_action, descend, distance_field, fmm_distance, path_length
from vlv.sim.classes import FORWARD, LEFT, RIGHT


def dijkstra_8(free: np.ndarray, src: tuple[int, int]) -> np.ndarray:
    """Shortest 8-connected grid path lengths (cells) from src: the graph-search reference."""
    dist = np.full(free.shape, np.inf)
    dist[src] = 0.0
    pq = [(0.0, src)]
    h, w = free.shape
    while pq:
        d, (i, j) = heapq.heappop(pq)
        if d > dist[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di or dj) and 0 <= a < h and 0 <= b < w and free[a, b]:
                    # a diagonal move may not cut an obstacle corner
                    if di and dj and not (free[i + di, j] and free[i, j + dj]):
                        continue
                    nd = d + math.hypot(di, dj)
                    if nd < dist[a, b]:
                        dist[a, b] = nd
                        heapq.heappush(pq, (nd, (a, b)))
    return dist


def toy_map() -> np.ndarray:
    """60 x 60 cells, a wall across the middle with a 6-cell gap near one end, a block in one half."""
    free = np.ones((60, 60), dtype=bool)
    free[30, :] = False
    free[30, 50:56] = True
    free[40:50, 10:20] = False
    return free


def test_fmm_matches_graph_search_and_path_avoids_obstacles() -> None:
    free = toy_map()
    goal, start = (5, 5), (55, 5)
    field = fmm_distance(free, [goal], dx=0.05)
    ref = dijkstra_8(free, goal) * 0.05
    d_fmm, d_ref = field[start], ref[start]
    # the detour through the gap: FMM (Euclidean) is no longer than the 8-connected path and
    # within the octile overestimate (<= 8.3%) of it
    assert math.isfinite(d_fmm)
    assert 0.92 * d_ref <= d_fmm <= d_ref * 1.001
    assert d_fmm > 0.05 * (55 - 5)  # longer than the straight line through the wall
    path = descend(field, start)
    assert path[0] == start and path[-1] == goal
    assert all(free[c] for c in path)  # never on an obstacle
    assert path_length(path, 0.05) == pytest.approx(d_ref, rel=0.05)
    # a closed wall makes the start unreachable
    closed = free.copy()
    closed[30, :] = False
    assert math.isinf(fmm_distance(closed, [goal], 0.05)[start])
    assert descend(fmm_distance(closed, [goal], 0.05), start) == []


def test_fmm_straight_corridor_exact() -> None:
    free = np.ones((5, 101), dtype=bool)
    field = fmm_distance(free, [(2, 0)], dx=0.05)
    assert field[2, 100] == pytest.approx(5.0, abs=0.03)
    with pytest.raises(ValueError, match="no source"):
        fmm_distance(free, [(-1, 500)], dx=0.05)


def test_backprojection_of_a_wall() -> None:
    # a wall 2 m ahead of a camera at (1, 1) looking along +y: planar depth is 2 everywhere
    depth = np.full((32, 32), 2.0, dtype=np.float32)
    wx, wy, wz = backproject(depth, 1.0, 1.0, math.pi / 2)
    assert np.allclose(wy, 3.0, atol=1e-5)
    assert wx.min() == pytest.approx(1.0 - 2.0 * (15.5 / 16.0), abs=1e-4)  # 90 deg HFOV: +-2 m at 2 m
    assert wx[0, 0] < wx[0, -1]  # image left is world -x here
    assert wz[0, 0] > 1.25 > wz[-1, 0]
    omap = OccupancyMap((1.0, 1.0), size_m=8.0)
    omap.integrate(depth, 1.0, 1.0, math.pi / 2)
    oi, oj = np.nonzero(omap.obstacle)
    _, ys = omap.cell_to_world(oi, oj)
    assert np.all(np.abs(ys - 3.0) <= 0.05)  # every obstacle cell on the wall line
    xs, ys = omap.cell_to_world(*np.nonzero(omap.free & ~omap.obstacle))
    assert ys.max() <= 3.05 and ys.min() >= 1.0  # free space between camera and wall (one cell)


def test_choose_action_turns_toward_and_follows_goal() -> None:
    omap = OccupancyMap((0.0, 0.0), size_m=6.0)
    field = distance_field(omap, (2.0, 0.0), [(0.0, 0.0)], radius=0.15, agent=(0.0, 0.0))
    assert choose_action(field, 0.0, 0.0, 0.0) == FORWARD
    assert choose_action(field, 0.0, 0.0, math.pi / 2) == RIGHT  # goal on the right
    assert choose_action(field, 0.0, 0.0, -math.pi / 2) == LEFT
    # a wall between agent and goal: forward is never chosen into it
    omap.obstacle[
        omap.world_to_cell(0.3, 0.0)[0] - 10 : omap.world_to_cell(0.3, 0.0)[0] + 3,
        omap.world_to_cell(0.3, 0.0)[1],
    ] = True
    field = distance_field(omap, (2.0, 0.0), [(0.0, 0.0)], radius=0.15, agent=(0.0, 0.0))
    assert choose_action(field, 0.0, 0.0, 0.0) != FORWARD
