"""Pictures of the navigation policy: trajectories with reasoning nodes, node panoramas, value maps."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from vlv.nav.agents import value_batch
from vlv.nav.high_level import NUM_VIEWS
from vlv.sim.agent import Pose
from vlv.sim.classes import TARGET_CLASSES, class_of
from vlv.sim.topdown import draw_topdown


def _figure(w: float, h: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h))
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path


def plot_trajectory(
    world: Any, agent: Any, target: int | str, path: str | Path, title: str | None = None
) -> Path:
    """The agent's last episode on the top-down map: trajectory, reasoning nodes (coloured by their
    best value), chosen short-term goals (x) and the target class's instances (red outline)."""
    c = class_of(target)
    house = world.house
    x0, y0, x1, y1 = house.bounds
    fig = _figure(max(4.0, (x1 - x0) * 0.6), max(4.0, (y1 - y0) * 0.6))
    ax = fig.add_subplot(1, 1, 1)
    nodes = np.array([[n.x, n.y] for n in agent.nodes]) if agent.nodes else None
    vals = np.array([float(np.max(n.values)) for n in agent.nodes]) if agent.nodes else None
    draw_topdown(
        house,
        ax,
        grid=world.grid,
        trajectory=np.asarray(agent.trajectory),
        points=nodes,
        values=vals,
        title=title or f"house {house.seed}: find {TARGET_CLASSES[c]}",
    )
    goals = np.array([g["goal"] for g in agent.chosen if g.get("goal") is not None])
    if len(goals):
        ax.plot(goals[:, 0], goals[:, 1], "x", color="tab:orange", ms=6, zorder=9, label="short-term goals")
    for obj in house.instances(TARGET_CLASSES[c]):
        ax.plot(obj.footprint[0], obj.footprint[1], "o", mfc="none", mec="red", ms=14, mew=2, zorder=9)
    return _save(fig, path)


def plot_panorama(node: Any, target: int | str, path: str | Path) -> Path:
    """A node's 12 views (the agent must keep images: `keep_images=True`) with f and D per view."""
    if node.rgb is None:
        raise ValueError("plot_panorama: the node has no images; build the agent with keep_images=True")
    c = class_of(target)
    fig = _figure(NUM_VIEWS * 1.3, 1.9)
    for k in range(NUM_VIEWS):
        ax = fig.add_subplot(1, NUM_VIEWS, k + 1)
        ax.imshow(node.rgb[k])
        ax.set_axis_off()
        ax.set_title(
            f"{math.degrees(node.yaws[k]) % 360:.0f}°\nf={node.values[k]:.2f} D={node.dets[k]:.2f}",
            fontsize=7,
        )
    fig.suptitle(f"node ({node.x:.1f}, {node.y:.1f}): {TARGET_CLASSES[c]}", fontsize=8)
    return _save(fig, path)


def value_map(
    world: Any, value_fn: Any, spacing: float = 0.5, yaws: int = 4, hfov: float = 90.0
) -> tuple[np.ndarray, np.ndarray]:
    """f(I, c) over a grid of navigable poses: (P, 2) positions and (P, 5) values (max over `yaws`).

    Renders `yaws` images per position; a 4-view value function gets the 12 directions of a node,
    each as its front/left/back/right stack, and the max over the 12."""
    grid = world.grid
    step = max(1, int(round(spacing / grid.resolution)))
    ii, jj = np.nonzero(grid.navigable[::step, ::step])
    pts = np.array([grid.cell_to_world(int(i) * step, int(j) * step) for i, j in zip(ii, jj, strict=True)])
    if len(pts) == 0:
        raise ValueError("value_map: the grid has no navigable cell")
    views = int(getattr(value_fn, "views", 1))
    n_yaw = NUM_VIEWS if views == 4 else yaws
    out = np.zeros((len(pts), len(TARGET_CLASSES)), dtype=np.float32)
    for p, (x, y) in enumerate(tqdm(pts, desc="value map", unit="pose")):
        angles = [2 * math.pi * k / n_yaw for k in range(n_yaw)]
        rgbs = np.stack([world.observe(Pose(x, y, a), hfov=hfov).rgb for a in angles])
        poses = np.array([[x, y, a] for a in angles])
        for c in range(len(TARGET_CLASSES)):
            out[p, c] = float(np.max(value_batch(value_fn, rgbs, c, poses)))
    return pts, out


def plot_value_map(world: Any, pts: np.ndarray, values: np.ndarray, path: str | Path) -> Path:
    """One top-down panel per class with the value map's points coloured by f."""
    house = world.house
    x0, y0, x1, y1 = house.bounds
    w, h = max(3.0, (x1 - x0) * 0.4), max(3.0, (y1 - y0) * 0.4)
    fig = _figure(w * len(TARGET_CLASSES), h)
    for c, name in enumerate(TARGET_CLASSES):
        ax = fig.add_subplot(1, len(TARGET_CLASSES), c + 1)
        draw_topdown(house, ax, show_labels=False, points=pts, values=values[:, c], title=f"f(I, {name})")
    return _save(fig, path)
