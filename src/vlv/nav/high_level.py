"""The high-level policy's pieces (supplementary S1): reasoning nodes, f_comb and the direction heap.

At each semantic reasoning node the agent takes 12 views 30 degrees apart. Each view becomes one
`Direction` with its value f(I, c), its detector score D(I, c) and the point 1.5 m from the node
along the view (the point whose estimated geodesic distance d from the agent enters f_comb):

    f_comb = l1 f(I, c) + l2 1[D(I, c) >= 0.5] (1 + D(I, c)) + 0.05 l3 max(10 - d, 0)      (S1)

`d` depends on where the agent is now, so `DirectionHeap.rescore` recomputes the spatial term of
every stored direction from one distance field before each pop. With one pop per node the heap
holds 11N + 1 entries at pop time, as the paper's footnote says; a popped direction without a
feasible goal, or a goal reached within `node_min_sep` of an existing node (no new scan), costs
an extra pop.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

NUM_VIEWS = 12
GOAL_OFFSET = 1.5  # metres from the node along the view ("an offset of 1.5 m", main paper)
# Where d is measured: the first of these offsets along the view that is reachable on the map. The
# nominal 1.5 m point may lie on an obstacle (e.g. the very object sought) while the low level can
# still use a goal of the 1-2 m ring; a nearer point pays its shortfall (GOAL_OFFSET - r), so a
# blocked direction never looks closer than an open one.
D_OFFSETS = (GOAL_OFFSET, 2.0, 1.0)


def f_comb(value: float, det: float, d: float, l1: float, l2: float, l3: float) -> float:
    """The paper's combined score of one direction (equation S1)."""
    detector = (1.0 + det) if det >= 0.5 else 0.0
    spatial = max(10.0 - d, 0.0) if math.isfinite(d) else 0.0
    return l1 * value + l2 * detector + 0.05 * l3 * spatial


@dataclass
class Direction:
    """One of a node's 12 views: where it points and what the value function and detector said."""

    node: int
    view: int
    yaw: float
    origin: tuple[float, float]
    value: float
    det: float
    d: float = math.inf
    score: float = 0.0

    @property
    def goal(self) -> tuple[float, float]:
        """The point GOAL_OFFSET metres from the node along the view."""
        return self.point(GOAL_OFFSET)

    def point(self, r: float) -> tuple[float, float]:
        """The point `r` metres from the node along the view."""
        return (self.origin[0] + r * math.cos(self.yaw), self.origin[1] + r * math.sin(self.yaw))


@dataclass
class Node:
    """A semantic reasoning node: position, the 12 view yaws and per-view values / detector scores."""

    x: float
    y: float
    yaws: np.ndarray
    values: np.ndarray
    dets: np.ndarray
    rgb: np.ndarray | None = None  # (12, H, W, 3) uint8, kept for pictures
    step: int = 0  # agent step at which the scan finished


@dataclass
class DirectionHeap:
    """A max-priority heap (heapq on negated scores) of directions under weights (l1, l2, l3).

    Ties are broken by a per-entry random key drawn from `rng` (seeded per episode), then by
    insertion order, so pops are deterministic for a given seed.
    """

    l1: float
    l2: float
    l3: float
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    _heap: list[tuple[float, float, int, Direction]] = field(default_factory=list)
    _count: int = 0

    def __len__(self) -> int:
        return len(self._heap)

    def score(self, direction: Direction) -> float:
        return f_comb(direction.value, direction.det, direction.d, self.l1, self.l2, self.l3)

    def push(self, direction: Direction) -> None:
        direction.score = self.score(direction)
        heapq.heappush(self._heap, (-direction.score, float(self.rng.random()), self._count, direction))
        self._count += 1

    def rescore(self, distance: Callable[[list[tuple[float, float]]], list[float]]) -> None:
        """Recompute every entry's spatial term from one call `distance(points) -> distances`.

        A direction's d is the distance to the first reachable of its D_OFFSETS points (inf if none).
        """
        if not self._heap or self.l3 == 0:
            return
        m = len(D_OFFSETS)
        points = [e[3].point(r) for e in self._heap for r in D_OFFSETS]
        flat = list(distance(points))
        entries = []
        for k, (_, tie, count, direction) in enumerate(self._heap):
            ds = flat[k * m : (k + 1) * m]
            d = next(
                (
                    v + max(GOAL_OFFSET - r, 0.0)
                    for v, r in zip(ds, D_OFFSETS, strict=True)
                    if math.isfinite(v)
                ),
                math.inf,
            )
            direction.d = float(d)
            direction.score = self.score(direction)
            entries.append((-direction.score, tie, count, direction))
        heapq.heapify(entries)
        self._heap = entries

    def pop(self) -> Direction:
        """Remove and return the direction with the highest f_comb."""
        if not self._heap:
            raise IndexError("pop from an empty DirectionHeap")
        return heapq.heappop(self._heap)[3]

    def directions(self) -> list[Direction]:
        return [e[3] for e in self._heap]
