"""Greedy shortest-path planning on a geodesic distance field, for V_syn tours.

`plan_action(grid, field, pose)` looks at every heading the agent can reach by turning (yaw + k *
30 degrees) and the point one forward step along it; the best heading is the one whose point is
reachable in a straight line and has the smallest geodesic distance to the goal. When it is the
current heading the action is FORWARD, otherwise the agent turns toward it (LEFT for
counter-clockwise). Replanning is just calling it again after any action, including a random one.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from vlv.sim.agent import Pose, path_clear, step_pose
from vlv.sim.classes import FORWARD, FORWARD_M, LEFT, NUM_MOVE_ACTIONS, RIGHT, TURN_DEG
from vlv.sim.grid import NavGrid

_TIE_M = 0.02  # metres: prefer going straight when another heading is better by less than this
_N_HEADINGS = int(round(360.0 / TURN_DEG))


class GreedyPlanner:
    """Greedy planner toward one goal (see module doc).

    Headings live on the lattice `yaw0 + m * 30 deg` of the tour's start yaw, and reachability is
    cached per (position, m), so the choice at a position does not depend on floating-point noise
    in the current yaw (no left-right dithering). A forward step that collided marks its heading
    blocked (`note_collision`).
    """

    def __init__(self, grid: NavGrid, goal: tuple[float, float], yaw0: float):
        self.grid = grid
        self.goal = goal
        self.field = grid.distance_field(*goal)
        self.yaw0 = yaw0
        self._value: dict[tuple[float, float, int], float] = {}

    def distance(self, pose: Pose) -> float:
        """Geodesic metres from the pose to the goal."""
        return self.grid.sample_field(self.field, pose.x, pose.y)

    def _m(self, yaw: float) -> int:
        return int(round((yaw - self.yaw0) / math.radians(TURN_DEG))) % _N_HEADINGS

    def _heading_value(self, x: float, y: float, m: int) -> float:
        key = (x, y, m)
        if key not in self._value:
            h = self.yaw0 + math.radians(TURN_DEG) * m
            nx, ny = x + FORWARD_M * math.cos(h), y + FORWARD_M * math.sin(h)
            clear = path_clear(self.grid, x, y, nx, ny)
            self._value[key] = self.grid.sample_field(self.field, nx, ny) if clear else math.inf
        return self._value[key]

    def note_collision(self, pose: Pose) -> None:
        self._value[(pose.x, pose.y, self._m(pose.yaw))] = math.inf

    def act(self, pose: Pose) -> int:
        """The greedy move action at `pose`."""
        cur = self._m(pose.yaw)
        values = [self._heading_value(pose.x, pose.y, m) for m in range(_N_HEADINGS)]
        best = int(np.argmin(values))
        if best == cur or values[cur] <= values[best] + _TIE_M:
            return FORWARD
        k = (best - cur) % _N_HEADINGS
        return LEFT if k <= _N_HEADINGS // 2 else RIGHT


def plan_action(grid: NavGrid, field: np.ndarray, pose: Pose) -> int:
    """One-off greedy action for a goal given by its distance field (no lattice memory)."""
    best_k, best_v, straight_v = 0, math.inf, math.inf
    for k in range(_N_HEADINGS):
        yaw = pose.yaw + math.radians(TURN_DEG) * k
        nx, ny = pose.x + FORWARD_M * math.cos(yaw), pose.y + FORWARD_M * math.sin(yaw)
        if not path_clear(grid, pose.x, pose.y, nx, ny):
            continue
        v = grid.sample_field(field, nx, ny)
        if k == 0:
            straight_v = v
        if v < best_v:
            best_k, best_v = k, v
    if best_k == 0 or straight_v <= best_v + _TIE_M:
        return FORWARD
    return LEFT if best_k <= _N_HEADINGS // 2 else RIGHT


def run_tour(
    grid: NavGrid,
    start: Pose,
    goal: tuple[float, float],
    rng: np.random.Generator,
    noise_prob: float = 0.2,
    goal_radius: float = FORWARD_M,
    max_steps: int | None = None,
    step: Callable[[Pose, int], tuple[Pose, bool]] | None = None,
) -> tuple[list[Pose], list[int], list[bool], list[bool]]:
    """Follow greedy plans from `start` to within `goal_radius` of `goal`; with probability
    `noise_prob` per step a uniformly random move action is executed instead (then replanned).

    Returns poses (T), actions (T-1), whether each action was random (T-1) and whether it
    collided (T-1). `step` defaults to
    `vlv.sim.agent.step_pose` on `grid`. Stops at `max_steps` (default: 6 steps per forward step of
    geodesic plus 40) if the goal is not reached.
    """
    if not 0.0 <= noise_prob <= 1.0:
        raise ValueError(f"noise_prob must be in [0, 1], got {noise_prob}")
    step = step or (lambda p, a: step_pose(grid, p, a))
    planner = GreedyPlanner(grid, goal, start.yaw)
    d0 = planner.distance(start)
    if not math.isfinite(d0):
        raise ValueError(f"goal {goal} is not reachable from start {tuple(start[:2])}")
    if max_steps is None:
        max_steps = int(6 * d0 / FORWARD_M) + 40
    poses: list[Pose] = [start]
    actions: list[int] = []
    randoms: list[bool] = []
    collisions: list[bool] = []
    pose = start
    while len(actions) < max_steps and planner.distance(pose) > goal_radius:
        is_random = bool(rng.random() < noise_prob)
        a = int(rng.integers(NUM_MOVE_ACTIONS)) if is_random else planner.act(pose)
        pose, collided = step(pose, a)
        if collided:
            planner.note_collision(pose)
        poses.append(pose)
        actions.append(a)
        randoms.append(is_random)
        collisions.append(bool(collided))
    return poses, actions, randoms, collisions


__all__ = ["plan_action", "run_tour", "FORWARD", "LEFT", "RIGHT"]
