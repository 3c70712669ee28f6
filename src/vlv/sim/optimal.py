"""How many robot actions a pose is from success: the ground truth of the optimal values.

The robot moves 0.25 m forward or turns 30 degrees in place, so from pose (x, y, yaw) success for class c
takes the forward steps that cover the geodesic distance beyond the 1 m success radius, plus the turns that
face the first leg of the shortest path. The heading of that leg is the direction, among 24 probes at
`probe_radius`, in which the class's geodesic distance field falls fastest. gamma ** actions is then the
optimal value of the pose under the clipped reward (1 once within the radius), turns counted.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vlv.sim.classes import FORWARD_M, SUCCESS_DISTANCE, TURN_DEG

PROBE_ANGLES = np.radians(np.arange(0.0, 360.0, 15.0))


def actions_to_success(grid: Any, x: float, y: float, yaw: float, c: int, probe_radius: float = 0.5) -> float:
    """Forward steps beyond the success radius plus the turns to face the shortest path (inf: unreachable)."""
    d = grid.distance_to_class(x, y, c)
    if not math.isfinite(d):
        return math.inf
    if d <= SUCCESS_DISTANCE:
        return 0.0
    forward = math.ceil((d - SUCCESS_DISTANCE) / FORWARD_M - 1e-9)
    ds = [grid.distance_to_class(x + probe_radius * math.cos(a), y + probe_radius * math.sin(a), c)
          for a in PROBE_ANGLES]
    best = float(PROBE_ANGLES[int(np.argmin(ds))])
    rel = abs((best - yaw + math.pi) % (2 * math.pi) - math.pi)
    return float(forward + int(round(math.degrees(rel) / TURN_DEG)))
