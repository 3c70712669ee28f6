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


# ---------------------------------------------------------------------------------------------------
# The planner's speed-ups must not change a single action: references of the plain formulations.


def reference_choose_action(field, x: float, y: float, yaw: float, lookahead: float = 0.5) -> int:
    """`choose_action` written point by point (the formulation the vectorised one replaced)."""
    from vlv.nav.planner import _wrap
    from vlv.sim.classes import FORWARD_M, TURN_DEG

    def clear(heading: float) -> bool:
        c, s = math.cos(heading), math.sin(heading)
        return all(field.free_at(x + t * c, y + t * s) for t in np.linspace(0.05, FORWARD_M, 6))

    here = field.at(x, y)
    step = math.radians(TURN_DEG)
    best = None
    for k in range(-5, 7):
        heading = yaw + k * step
        if not clear(heading):
            continue
        v = field.at(x + FORWARD_M * math.cos(heading), y + FORWARD_M * math.sin(heading))
        if best is None or (v, abs(k), -k) < best:
            best = (v, abs(k), -k)
    if best is not None and best[0] < here - 1e-3:
        return FORWARD if best[2] == 0 else (LEFT if -best[2] > 0 else RIGHT)
    a, b = field.local(x, y)
    h, w = field.values.shape
    r = max(1, int(round(lookahead / field.omap.resolution)))
    a0, a1, b0, b1 = max(a - r, 0), min(a + r + 1, h), max(b - r, 0), min(b + r + 1, w)
    ii, jj = np.mgrid[a0:a1, b0:b1]
    sub = np.where((ii - a) ** 2 + (jj - b) ** 2 <= r * r, field.values[a0:a1, b0:b1], np.inf)
    kk = int(np.argmin(sub))
    tx, ty = field.omap.cell_to_world(ii.ravel()[kk] + field.window[0], jj.ravel()[kk] + field.window[1])
    return LEFT if _wrap(math.atan2(ty - y, tx - x) - yaw) >= 0 else RIGHT


def walled_map() -> tuple[OccupancyMap, np.ndarray]:
    """A 6 m map centred on (0, 0) and its true obstacles: a wall at y = 0.5 with a gap at x in [1.2, 1.8],
    and a pillar at (-1, -1)."""
    omap = OccupancyMap((0.0, 0.0), size_m=6.0)
    truth = np.zeros_like(omap.obstacle)
    xs, ys = omap.cell_to_world(*np.indices(truth.shape))
    truth |= (np.abs(ys - 0.5) < 0.06) & ~((xs > 1.2) & (xs < 1.8))
    truth |= np.hypot(xs + 1.0, ys + 1.0) < 0.3
    return omap, truth


def test_vectorised_choose_action_matches_reference_on_fixed_maps() -> None:
    omap, truth = walled_map()
    omap.obstacle |= truth
    rng = np.random.default_rng(0)
    n = 0
    for goal in [(0.0, 2.0), (-2.0, -2.0), (2.2, 1.0)]:
        for narrow in (None, 2.0):
            field = distance_field(omap, goal, [(0.0, -1.5)], radius=0.15, agent=(0.0, -1.5), narrow=narrow)
            for x, y, yaw in zip(rng.uniform(-2.8, 2.8, 150), rng.uniform(-2.8, 2.8, 150),
                                 rng.uniform(-math.pi, math.pi, 150), strict=True):
                x, y, yaw = float(x), float(y), float(yaw)
                if field.free_at(x, y) and math.isfinite(field.at(x, y)):
                    assert choose_action(field, x, y, yaw) == reference_choose_action(field, x, y, yaw)
                    n += 1
    assert n > 300


class WideBandPolicy:
    """The low-level policy as it planned before the tight band: every plan in the give-up-limit band."""

    def __new__(cls, omap: OccupancyMap):
        from vlv.nav.low_level import LowLevelPolicy, Status

        class _Wide(LowLevelPolicy):
            def _replan(self, x: float, y: float) -> Status | None:
                limit = self.too_far_ratio * self.d0 + 1.0
                field = distance_field(self.omap, self.goal, [(x, y)], self.radius, agent=(x, y),
                                       narrow=limit)
                self._version = self.omap.version
                if not field.free_at(*self.goal):
                    return Status.INFEASIBLE
                remaining = field.at(x, y)
                if not math.isfinite(remaining) or remaining > self.too_far_ratio * self.d0 + 0.5:
                    return Status.TOO_FAR
                self._field, self._band = field, math.inf
                return None

        return _Wide(omap)


def drive(policy, omap: OccupancyMap, truth: np.ndarray, start: tuple[float, float, float],
          goal: tuple[float, float], reveal: float, max_steps: int = 150) -> list:
    """Run the low-level policy on the true map: obstacles within `reveal` metres are revealed each step, a
    forward step moves 0.25 m unless the agent's disc would touch a true obstacle. Returns every action and
    the final status."""
    from vlv.nav.low_level import Status
    from vlv.sim.classes import FORWARD_M, TURN_DEG

    xs, ys = omap.cell_to_world(*np.indices(truth.shape))
    x, y, yaw = start
    assert policy.start([goal], x, y)
    out: list = []
    for _ in range(max_steps):
        omap.obstacle |= truth & (np.hypot(xs - x, ys - y) < reveal)
        omap.version += 1
        a = policy.step(x, y, yaw)
        out.append(a)
        if isinstance(a, Status):
            break
        if a == FORWARD:
            nx, ny = x + FORWARD_M * math.cos(yaw), y + FORWARD_M * math.sin(yaw)
            if not (truth & (np.hypot(xs - nx, ys - ny) < 0.1)).any():
                x, y = nx, ny
        else:
            yaw += math.radians(TURN_DEG) * (1 if a == LEFT else -1)
    return out


@pytest.mark.parametrize("reveal", [math.inf, 1.5])
@pytest.mark.parametrize(("start", "goal"), [((0.0, -1.5, 0.0), (0.0, 1.5)), ((-2.0, -2.0, 1.0), (1.5, 0.0)),
                                             ((1.5, -0.5, 3.0), (-1.8, -0.2))])
def test_tight_band_replanning_acts_as_the_wide_band(start, goal, reveal: float) -> None:
    from vlv.nav.low_level import LowLevelPolicy, Status

    omap_new, truth = walled_map()
    omap_ref, _ = walled_map()
    policy = LowLevelPolicy(omap_new, too_far_ratio=3.0)  # a far give-up limit: the tight band is tighter
    new = drive(policy, omap_new, truth, start, goal, reveal)
    ref = WideBandPolicy(omap_ref)
    ref.too_far_ratio = 3.0
    assert new == drive(ref, omap_ref, truth, start, goal, reveal)
    assert len(new) > 8
    if reveal == math.inf:  # the whole map known from the start: the goal is reached
        assert new[-1] == Status.REACHED
