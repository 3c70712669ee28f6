"""An egocentric-built metric occupancy map (Elfes 1989) from depth frames and the known pose.

The map is a square of `size_m` metres at `resolution` metres per cell centred on the episode's
start; cell `(i, j)` covers world `x in [ox + j*res, ox + (j+1)*res)`, `y in [oy + i*res, ...)`.
Each depth frame is back-projected with the pinhole intrinsics implied by the horizontal field of
view (square pixels, principal point at the image centre, camera level at `camera_height`).
Points whose height lies in `obstacle_band` are obstacles; the floor seen in each image column,
up to the nearest obstacle in that column, is marked free (the visible fan). Cells never seen are
unknown; planners treat them as free (as map-and-plan baselines do). Obstacles are sticky: with
perfect depth and pose a seen obstacle is never cleared.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from vlv.sim.classes import AGENT_RADIUS, CAMERA_HEIGHT, FORWARD_M, HFOV_DEG


def backproject(
    depth: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    hfov_deg: float = HFOV_DEG,
    camera_height: float = CAMERA_HEIGHT,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World coordinates (X, Y, Z), each `H x W`, of every pixel of a planar (z-buffer) depth image.

    The camera looks along `yaw` from `(x, y, camera_height)`; image columns run left to right,
    rows top to bottom. `depth` is the distance along the optical axis in metres.
    """
    if depth.ndim != 2:
        raise ValueError(f"backproject: depth must be H x W, got shape {depth.shape}")
    h, w = depth.shape
    f = (w / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    u = (np.arange(w, dtype=np.float32) + 0.5 - w / 2.0) / f  # right, per unit depth
    v = (h / 2.0 - (np.arange(h, dtype=np.float32) + 0.5)) / f  # up, per unit depth
    fwd = depth.astype(np.float32)
    right = fwd * u[None, :]
    up = fwd * v[:, None]
    c, s = math.cos(yaw), math.sin(yaw)
    wx = x + fwd * c + right * s
    wy = y + fwd * s - right * c
    wz = camera_height + up
    return wx, wy, wz


class OccupancyMap:
    """Obstacle / free / unknown cells built incrementally from depth frames (see module docstring)."""

    def __init__(
        self,
        center: tuple[float, float],
        size_m: float = 40.0,
        resolution: float = 0.05,
        obstacle_band: tuple[float, float] = (0.1, 1.6),
        max_range: float = 5.0,
        hfov_deg: float = HFOV_DEG,
        camera_height: float = CAMERA_HEIGHT,
    ) -> None:
        if resolution <= 0 or size_m <= 0:
            raise ValueError(f"OccupancyMap: size_m and resolution must be > 0, got {size_m}, {resolution}")
        if not obstacle_band[0] < obstacle_band[1]:
            raise ValueError(
                f"OccupancyMap: obstacle_band must be (low, high) with low < high, got {obstacle_band}"
            )
        self.resolution = float(resolution)
        self.n = int(math.ceil(size_m / resolution))
        self.origin = (center[0] - self.n * resolution / 2.0, center[1] - self.n * resolution / 2.0)
        self.obstacle = np.zeros((self.n, self.n), dtype=bool)
        self.free = np.zeros((self.n, self.n), dtype=bool)
        self.obstacle_band = obstacle_band
        self.max_range = float(max_range)
        self.hfov_deg = float(hfov_deg)
        self.camera_height = float(camera_height)
        self.version = 0  # bumped whenever obstacle cells are added (planners replan on change)
        self._bbox = [self.n, self.n, -1, -1]  # i0, j0, i1, j1 of everything marked

    # ---------------------------------------------------------------- coordinates
    def world_to_cell(self, x: float | np.ndarray, y: float | np.ndarray) -> tuple:
        """Cell indices (i, j) = (row from y, column from x); may lie outside the map."""
        if type(x) is float and type(y) is float and math.isfinite(x) and math.isfinite(y):
            # the planner asks for single points tens of thousands of times per episode: plain float
            # arithmetic is the same IEEE double computation as the array path, 20x cheaper
            ox, oy = float(self.origin[0]), float(self.origin[1])
            return math.floor((y - oy) / self.resolution), math.floor((x - ox) / self.resolution)
        j = np.floor((np.asarray(x) - self.origin[0]) / self.resolution).astype(np.int64)
        i = np.floor((np.asarray(y) - self.origin[1]) / self.resolution).astype(np.int64)
        if j.ndim == 0:
            return int(i), int(j)
        return i, j

    def cell_to_world(self, i: int | np.ndarray, j: int | np.ndarray) -> tuple:
        """World coordinates of a cell's centre."""
        x = self.origin[0] + (np.asarray(j) + 0.5) * self.resolution
        y = self.origin[1] + (np.asarray(i) + 0.5) * self.resolution
        if np.ndim(x) == 0:
            return float(x), float(y)
        return x, y

    def inside(self, i: int, j: int) -> bool:
        return 0 <= i < self.n and 0 <= j < self.n

    @property
    def explored(self) -> np.ndarray:
        """Cells seen as free or obstacle."""
        return self.free | self.obstacle

    def known_bbox(self) -> tuple[int, int, int, int]:
        """(i0, j0, i1, j1) inclusive bounds of every marked cell (empty map: an empty box)."""
        return tuple(self._bbox)  # type: ignore[return-value]

    def _grow_bbox(self, i: np.ndarray, j: np.ndarray) -> None:
        if i.size == 0:
            return
        b = self._bbox
        b[0], b[1] = min(b[0], int(i.min())), min(b[1], int(j.min()))
        b[2], b[3] = max(b[2], int(i.max())), max(b[3], int(j.max()))

    # ---------------------------------------------------------------- updates
    def _mark_obstacles(self, i: np.ndarray, j: np.ndarray) -> None:
        ok = (i >= 0) & (i < self.n) & (j >= 0) & (j < self.n)
        i, j = i[ok], j[ok]
        if i.size == 0:
            return
        new = ~self.obstacle[i, j]
        if new.any():
            self.obstacle[i[new], j[new]] = True
            self.version += 1
            self._grow_bbox(i[new], j[new])

    def integrate(self, depth: np.ndarray, x: float, y: float, yaw: float) -> None:
        """Add one depth frame taken from pose (x, y, yaw)."""
        wx, wy, wz = backproject(depth, x, y, yaw, self.hfov_deg, self.camera_height)
        d = depth
        valid = np.isfinite(d) & (d > 0.05) & (d < self.max_range)
        lo, hi = self.obstacle_band
        obst = valid & (wz > lo) & (wz < hi)
        rng = np.hypot(wx - x, wy - y)
        # Free fan: per column, from the nearest seen point (the camera cannot see the floor right
        # below it) to the nearest obstacle, else to the farthest seen point.
        big = np.float32(1e9)
        r_obs = np.where(obst, rng, big).min(axis=0)
        seen = np.isfinite(d) & (d > 0.05)
        r_seen = np.where(seen, np.minimum(rng, self.max_range), 0.0).max(axis=0)
        r_near = np.where(seen, rng, big).min(axis=0)
        r_free = np.where(r_obs < big, r_obs, r_seen)
        r_near = np.minimum(r_near, r_free)
        h, w = depth.shape
        f = (w / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)
        ang = yaw - np.arctan((np.arange(w) + 0.5 - w / 2.0) / f)
        ca, sa = np.cos(ang), np.sin(ang)
        px = np.concatenate([x + r_free * ca, (x + r_near * ca)[::-1]])
        py = np.concatenate([y + r_free * sa, (y + r_near * sa)[::-1]])
        # fillPoly puts pixel centres at integer coordinates; cell j's centre is at j + 0.5.
        cells = np.stack(
            [(px - self.origin[0]) / self.resolution - 0.5, (py - self.origin[1]) / self.resolution - 0.5],
            axis=1,
        )
        lo_c = np.maximum(np.floor(cells.min(axis=0)).astype(int) - 1, 0)
        hi_c = np.minimum(np.ceil(cells.max(axis=0)).astype(int) + 1, self.n - 1)
        if (hi_c >= lo_c).all():
            fan = np.zeros((hi_c[1] - lo_c[1] + 1, hi_c[0] - lo_c[0] + 1), dtype=np.uint8)
            pts = np.round((cells - lo_c) * 8).astype(np.int32)
            cv2.fillPoly(fan, [pts], 1, lineType=cv2.LINE_8, shift=3)
            fi, fj = np.nonzero(fan)
            fi, fj = fi + lo_c[1], fj + lo_c[0]
            self.free[fi, fj] = True
            self._grow_bbox(fi, fj)
        oi, oj = self.world_to_cell(wx[obst], wy[obst])
        self._mark_obstacles(np.asarray(oi).ravel(), np.asarray(oj).ravel())

    def mark_free_disc(self, x: float, y: float, radius: float = AGENT_RADIUS) -> None:
        """Mark the cells under the agent's footprint free (it stands there)."""
        i, j = self.world_to_cell(x, y)
        r = int(math.ceil(radius / self.resolution))
        ii, jj = np.mgrid[i - r : i + r + 1, j - r : j + r + 1]
        ok = ((ii - i) ** 2 + (jj - j) ** 2 <= r * r) & (ii >= 0) & (ii < self.n) & (jj >= 0) & (jj < self.n)
        self.free[ii[ok], jj[ok]] = True
        self._grow_bbox(ii[ok], jj[ok])

    def mark_collision(self, x: float, y: float, yaw: float, radius: float = AGENT_RADIUS) -> None:
        """A forward step from (x, y, yaw) was blocked: mark a short segment ahead as obstacle."""
        dist = radius + FORWARD_M * 0.6
        half = radius
        c, s = math.cos(yaw), math.sin(yaw)
        ts = np.linspace(-half, half, 7)
        px = x + dist * c - ts * s
        py = y + dist * s + ts * c
        i, j = self.world_to_cell(px, py)
        self._mark_obstacles(np.asarray(i), np.asarray(j))

    def traversible(
        self, radius: float = AGENT_RADIUS + 0.05, window: tuple[int, int, int, int] | None = None
    ) -> np.ndarray:
        """Cells a disc of `radius` can occupy: obstacles dilated by the radius; unknown counts as free.

        With `window=(i0, j0, i1, j1)` (inclusive) only that sub-array is returned.
        """
        i0, j0, i1, j1 = window if window is not None else (0, 0, self.n - 1, self.n - 1)
        r = int(math.ceil(radius / self.resolution))
        pad = r + 1
        a0, b0 = max(i0 - pad, 0), max(j0 - pad, 0)
        a1, b1 = min(i1 + pad, self.n - 1), min(j1 + pad, self.n - 1)
        obst = self.obstacle[a0 : a1 + 1, b0 : b1 + 1].astype(np.uint8)
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        dil = cv2.dilate(obst, kernel) if r > 0 else obst
        sub = dil[i0 - a0 : i1 - a0 + 1, j0 - b0 : j1 - b0 + 1]
        return sub == 0
