"""The robot model: a pose and the effect of one action (paper, "Robot Model").

FORWARD moves FORWARD_M = 0.25 m along the heading unless the agent's disc (radius AGENT_RADIUS)
would touch an obstacle anywhere along the way; then the pose is unchanged and the step reports a
collision. Because the navigable grid is already eroded by the agent radius, "the swept disc touches
nothing" is checked as "every point of the centre's segment, sampled every half cell, lies on a
navigable cell". LEFT / RIGHT turn by +/- TURN_DEG (counter-clockwise positive); STOP does nothing.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from vlv.sim.classes import ACTIONS, FORWARD, FORWARD_M, LEFT, RIGHT, STOP, TURN_DEG
from vlv.sim.grid import NavGrid


class Pose(NamedTuple):
    """Agent pose: position (x, y) in metres and heading yaw in radians (0 = +x, CCW positive)."""

    x: float
    y: float
    yaw: float


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2 * math.pi)
    if a <= 0:
        a += 2 * math.pi
    return a - math.pi


def path_clear(grid: NavGrid, x0: float, y0: float, x1: float, y1: float) -> bool:
    """Whether the agent centre can move in a straight line from (x0, y0) to (x1, y1) on the grid."""
    length = math.hypot(x1 - x0, y1 - y0)
    n = max(int(math.ceil(length / (grid.resolution / 2))), 1)
    t = np.linspace(0.0, 1.0, n + 1)
    xs = x0 + t * (x1 - x0)
    ys = y0 + t * (y1 - y0)
    j = np.floor((xs - grid.origin[0]) / grid.resolution + 1e-9).astype(int)
    i = np.floor((ys - grid.origin[1]) / grid.resolution + 1e-9).astype(int)
    h, w = grid.shape
    if (i < 0).any() or (j < 0).any() or (i >= h).any() or (j >= w).any():
        return False
    return bool(grid.navigable[i, j].all())


def step_pose(grid: NavGrid, pose: Pose, action: int) -> tuple[Pose, bool]:
    """Apply one action; returns (new pose, collided). A blocked FORWARD leaves the pose unchanged."""
    if action == FORWARD:
        nx = pose.x + FORWARD_M * math.cos(pose.yaw)
        ny = pose.y + FORWARD_M * math.sin(pose.yaw)
        if path_clear(grid, pose.x, pose.y, nx, ny):
            return Pose(nx, ny, pose.yaw), False
        return pose, True
    if action == LEFT:
        return Pose(pose.x, pose.y, wrap_angle(pose.yaw + math.radians(TURN_DEG))), False
    if action == RIGHT:
        return Pose(pose.x, pose.y, wrap_angle(pose.yaw - math.radians(TURN_DEG))), False
    if action == STOP:
        return pose, False
    raise ValueError(f"unknown action {action!r}; expected one of {list(range(len(ACTIONS)))} {ACTIONS}")


def greedy_action(grid: NavGrid, pose: Pose, field: np.ndarray, stop_distance: float = 0.0) -> int:
    """The move that follows a geodesic distance field downhill (shortest-path expert).

    `field` is a distance field of `grid` (`grid.distance_field(x, y)` for a point goal,
    `grid.class_distance(c)` for a class, with stop_distance=SUCCESS_DISTANCE). Of the 12 headings the
    agent can reach by turning (yaw + k * 30 deg), the one whose collision-free 0.25 m step lowers
    the field most wins: FORWARD when it is the current heading, else the shorter turn towards it
    (LEFT for k = 1..6). STOP when the field at the pose is <= stop_distance or no step lowers it.
    """
    here = grid.sample_field(field, pose.x, pose.y)
    if here <= stop_distance:
        return STOP
    best_k, best = -1, here - 1e-6
    step = math.radians(TURN_DEG)
    for k in range(int(round(360 / TURN_DEG))):
        yaw = pose.yaw + k * step
        nx, ny = pose.x + FORWARD_M * math.cos(yaw), pose.y + FORWARD_M * math.sin(yaw)
        if not path_clear(grid, pose.x, pose.y, nx, ny):
            continue
        v = grid.sample_field(field, nx, ny)
        if v < best - 1e-9:
            best_k, best = k, v
    if best_k < 0:
        return STOP
    if best_k == 0:
        return FORWARD
    return LEFT if best_k <= 6 else RIGHT
