"""2D geometry helpers shared by the house-generator tests."""

from __future__ import annotations

import math

import numpy as np

from vlv.sim.house import Box, House


def corners(cx: float, cy: float, hx: float, hy: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])


def obb_overlap(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Separating-axis test of two convex quads; True when they overlap by more than `tol` metres."""
    for poly in (a, b):
        for k in range(4):
            edge = poly[(k + 1) % 4] - poly[k]
            axis = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            pa, pb = a @ axis, b @ axis
            if pa.max() - tol <= pb.min() or pb.max() - tol <= pa.min():
                return False
    return True


def part_points(p: Box) -> np.ndarray:
    """Corner points of a part's 2D outline (a cylinder as its 8-point bounding octagon's square)."""
    if p.shape == "cylinder":
        r = p.half_extents[0]
        return corners(p.center[0], p.center[1], r, r, 0.0)
    return corners(p.center[0], p.center[1], p.half_extents[0], p.half_extents[1], p.yaw)


def in_wall(house: House, x: float, y: float) -> bool:
    for w in house.walls:
        if abs(x - w.center[0]) <= w.half_extents[0] + 1e-9 \
                and abs(y - w.center[1]) <= w.half_extents[1] + 1e-9:
            return True
    return False
