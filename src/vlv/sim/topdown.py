"""Top-down maps of a house (matplotlib, no pyplot state) and a plain free-space raster.

`draw_topdown(house, ax)` fills rooms with their floor colour and names them, draws walls, doors
and every object's footprint with its category (target classes outlined in red), and takes
optional layers: an occupancy grid underneath, a trajectory, and points coloured by values.
`save_topdown(house, path)` writes it as a PNG. `rasterize(house)` is the free space an agent
of radius `radius` can stand in (walls and obstacle footprints grown by the radius), used to
check connectivity independently of `vlv.sim.grid`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vlv.sim.classes import AGENT_RADIUS, TARGET_CLASSES
from vlv.sim.house import House, SceneObject

SHORT = {"living_room": "living", "dining_room": "dining", "dining_table": "table", "coffee_table": "c.table",
         "nightstand": "n.stand", "bookshelf": "shelf", "tv_stand": "tv"}


def _corners(fp: tuple[float, float, float, float, float]) -> np.ndarray:
    cx, cy, hx, hy, yaw = fp
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])


def _grid_layer(grid: Any, extent: tuple[float, float, float, float] | None) -> tuple[np.ndarray, tuple]:
    """(image, extent) from a NavGrid-like object (navigable, origin, resolution) or a 2-D array."""
    if hasattr(grid, "navigable"):
        arr = np.asarray(grid.navigable)
        x0, y0 = grid.origin
        r = grid.resolution
        return arr, (x0, x0 + arr.shape[1] * r, y0, y0 + arr.shape[0] * r)
    arr = np.asarray(grid)
    if arr.ndim != 2:
        raise ValueError(f"grid must be a NavGrid or a 2-D array, got shape {arr.shape}")
    if extent is None:
        raise ValueError("a 2-D array grid needs grid_extent=(x0, y0, x1, y1)")
    return arr, (extent[0], extent[2], extent[1], extent[3])


def draw_topdown(house: House, ax: Any = None, grid: Any = None, show_labels: bool = True, *,
                 trajectory: np.ndarray | None = None, points: np.ndarray | None = None,
                 values: np.ndarray | None = None, title: str | None = None,
                 grid_extent: tuple[float, float, float, float] | None = None) -> Any:
    """Draw `house` on a matplotlib Axes (a new figure when `ax` is None) and return the Axes.

    `grid`: a `NavGrid` or a 2-D array (with `grid_extent`) drawn under the plan; `trajectory`:
    (N, >=2) x, y positions drawn as a line; `points`: (N, 2) positions, coloured by `values` (N,).
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon, Rectangle

    if ax is None:
        x0, y0, x1, y1 = house.bounds
        ax = Figure(figsize=(max(4.0, (x1 - x0) * 0.6), max(4.0, (y1 - y0) * 0.6))).add_subplot(1, 1, 1)
    for room in house.rooms:
        x0, y0, x1, y1 = room.rect
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=room.floor_rgba[:3], edgecolor="none",
                               zorder=0))
    if grid is not None:
        arr, ext = _grid_layer(grid, grid_extent)
        ax.imshow(np.where(arr, np.nan, 1.0), origin="lower", extent=ext, cmap="Greys", vmin=0, vmax=2,
                  alpha=0.45, zorder=1, interpolation="nearest")
    for w in house.walls:
        fp = (w.center[0], w.center[1], w.half_extents[0], w.half_extents[1], w.yaw)
        ax.add_patch(Polygon(_corners(fp), closed=True, facecolor=(0.2, 0.2, 0.22), edgecolor="none",
                             zorder=2))
    for d in house.doors:
        dx, dy = (d.width / 2, 0.0) if d.axis == "x" else (0.0, d.width / 2)
        ax.plot([d.x - dx, d.x + dx], [d.y - dy, d.y + dy], color=(0.95, 0.75, 0.2), lw=2.5, zorder=3)
    for obj in sorted(house.objects, key=lambda o: o.obstacle):
        _draw_object(ax, obj, show_labels)
    if show_labels:
        for room in house.rooms:
            x0, y0, x1, y1 = room.rect
            ax.text((x0 + x1) / 2, y1 - 0.25, SHORT.get(room.kind, room.kind), ha="center", va="top",
                    fontsize=8, style="italic", color=(0.1, 0.1, 0.3), zorder=6,
                    bbox={"facecolor": "white", "alpha": 0.6, "pad": 1, "edgecolor": "none"})
    if trajectory is not None and len(trajectory) > 0:
        t = np.asarray(trajectory, dtype=float)
        if t.ndim != 2 or t.shape[1] < 2:
            raise ValueError(f"trajectory must be (N, >=2) positions, got shape {t.shape}")
        ax.plot(t[:, 0], t[:, 1], "-", color="tab:blue", lw=1.5, zorder=7)
        ax.plot(t[:1, 0], t[:1, 1], "o", color="tab:green", ms=6, zorder=8)
        ax.plot(t[-1:, 0], t[-1:, 1], "*", color="tab:red", ms=9, zorder=8)
    if points is not None and len(points) > 0:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] < 2:
            raise ValueError(f"points must be (N, 2) positions, got shape {pts.shape}")
        if values is not None and len(values) != len(pts):
            raise ValueError(f"values has {len(values)} entries for {len(pts)} points")
        sc = ax.scatter(pts[:, 0], pts[:, 1], c=values if values is not None else "tab:purple", s=14,
                        cmap="viridis", zorder=7)
        if values is not None:
            ax.figure.colorbar(sc, ax=ax, shrink=0.7)
    x0, y0, x1, y1 = house.bounds
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(title if title is not None else f"house {house.seed}", fontsize=9)
    return ax


def _draw_object(ax: Any, obj: SceneObject, show_labels: bool) -> None:
    from matplotlib.patches import Polygon

    target = obj.category in TARGET_CLASSES
    colour = obj.parts[0].rgba[:3] if obj.parts else (0.5, 0.5, 0.5)
    ax.add_patch(Polygon(_corners(obj.footprint), closed=True, facecolor=colour,
                         alpha=0.9 if obj.obstacle else 0.35, zorder=4 if obj.obstacle else 1.5,
                         edgecolor="red" if target else (0.25, 0.25, 0.25), lw=1.6 if target else 0.5,
                         linestyle="-" if obj.obstacle else "--"))
    if show_labels and obj.obstacle:
        ax.text(obj.footprint[0], obj.footprint[1], SHORT.get(obj.category, obj.category), ha="center",
                va="center", fontsize=6.5 if target else 5, weight="bold" if target else "normal",
                color="darkred" if target else "black", zorder=5)


def save_topdown(house: House, path: str | Path, dpi: int = 110, **kwargs: Any) -> Path:
    """Write `draw_topdown(house, **kwargs)` to a PNG at `path` (parent folders are created)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    x0, y0, x1, y1 = house.bounds
    fig = Figure(figsize=(max(4.0, (x1 - x0) * 0.55), max(4.0, (y1 - y0) * 0.55)))
    FigureCanvasAgg(fig)
    draw_topdown(house, fig.add_subplot(1, 1, 1), **kwargs)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def rasterize(house: House, resolution: float = 0.05, radius: float = AGENT_RADIUS
              ) -> tuple[np.ndarray, tuple[float, float]]:
    """(free, origin): cells (row = y) where a disc of `radius` fits clear of walls and obstacles.

    Free space is the room interiors plus door openings, minus walls and obstacle footprints
    (each drawn as its exact oriented rectangle), eroded by a disc of `radius`.
    """
    if not resolution > 0:
        raise ValueError(f"resolution must be > 0, got {resolution}")
    x0, y0, x1, y1 = house.bounds
    shape = (int(math.ceil((y1 - y0) / resolution)), int(math.ceil((x1 - x0) / resolution)))
    inside = np.zeros(shape, np.uint8)
    blocked = np.zeros(shape, np.uint8)

    def fill(mask: np.ndarray, fp: tuple[float, float, float, float, float]) -> None:
        pts = (_corners(fp) - np.array([x0, y0])) / resolution - 0.5
        cv2.fillPoly(mask, [np.round(pts).astype(np.int32)], 1)

    for r in house.rooms:
        rx0, ry0, rx1, ry1 = r.rect
        fill(inside, ((rx0 + rx1) / 2, (ry0 + ry1) / 2, (rx1 - rx0) / 2, (ry1 - ry0) / 2, 0.0))
    for d in house.doors:
        hx, hy = (d.width / 2, 0.1) if d.axis == "x" else (0.1, d.width / 2)
        fill(inside, (d.x, d.y, hx, hy, 0.0))
    for w in house.walls:
        fill(blocked, (w.center[0], w.center[1], w.half_extents[0], w.half_extents[1], w.yaw))
    for o in house.objects:
        if o.obstacle:
            fill(blocked, o.footprint)
    free = (inside > 0) & (blocked == 0)
    k = int(math.ceil(radius / resolution))
    disc = (np.add.outer(np.arange(-k, k + 1) ** 2, np.arange(-k, k + 1) ** 2) <= (radius / resolution) ** 2)
    free = cv2.erode(free.astype(np.uint8), disc.astype(np.uint8), borderValue=0) > 0
    return free, (x0, y0)
