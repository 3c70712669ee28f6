"""Look at houses: `python -m vlv.sim.show --split test --n 5 --out DIR [--world-seed 0 --size 128]`.

For each house writes `house_<k>_<seed>_map.png` (top-down map: sim-gen's
`vlv.sim.topdown.save_topdown` when present, else a minimal drawing here) and
`house_<k>_<seed>_views.png`, a contact sheet of RGB, depth and segmentation frames from one pose
per room (up to 8 rooms), each facing the direction that shows the most kinds of furniture.
`--seeds 3,8` draws those house seeds instead of a split, `--fixture` the hand-made test house,
`--one-finish 1` the same houses with one floor and one wall finish throughout (`sim.one_finish`).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import patches  # noqa: E402
from tqdm import tqdm  # noqa: E402

from vlv.sim.agent import Pose  # noqa: E402
from vlv.sim.classes import CONTEXT_CLASSES, SEG_CONTEXT_OFFSET, SEG_TARGET_OFFSET, TARGET_CLASSES  # noqa: E402
from vlv.sim.fixtures import two_room_house  # noqa: E402
from vlv.sim.generate import generate_house  # noqa: E402
from vlv.sim.house import House  # noqa: E402
from vlv.sim.splits import split_seeds  # noqa: E402
from vlv.sim.topdown import save_topdown  # noqa: E402
from vlv.sim.world import World  # noqa: E402

MAX_VIEWS = 8
_N_SEG = SEG_CONTEXT_OFFSET + len(CONTEXT_CLASSES)


def parse_args(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m vlv.sim.show", description=__doc__.splitlines()[0])
    ap.add_argument("--split", default="test", help="train | test | video | external")
    ap.add_argument("--n", type=int, default=5, help="the first n houses of the split")
    ap.add_argument("--out", type=Path, default=Path("show"), help="output folder")
    ap.add_argument("--world-seed", type=int, default=0)
    ap.add_argument("--size", type=int, default=128, help="view size in pixels")
    ap.add_argument("--fixture", action="store_true", help="the hand-made two-room test house")
    ap.add_argument("--seeds", default="", help="comma-separated house seeds instead of a split")
    ap.add_argument("--one-finish", type=float, default=0.0, help="sim.one_finish: one floor and wall finish")
    ns = ap.parse_args(argv)
    if ns.size <= 0:
        raise ValueError(f"--size must be a positive integer, got {ns.size}")
    return ns


def seg_palette() -> np.ndarray:
    """uint8 (N, 3) colours per segmentation id: black structure, strong target colours, pale context."""
    pal = np.zeros((_N_SEG, 3), dtype=np.uint8)
    tab = plt.get_cmap("tab10")
    for c in range(len(TARGET_CLASSES)):
        pal[SEG_TARGET_OFFSET + c] = np.array(tab(c)[:3]) * 255
    pastel = plt.get_cmap("Pastel1")
    for k in range(len(CONTEXT_CLASSES)):
        pal[SEG_CONTEXT_OFFSET + k] = np.array(pastel(k % 9)[:3]) * 200
    return pal


def view_poses(world: World, probe_size: int = 48) -> list[tuple[str, Pose]]:
    """One pose per room (up to MAX_VIEWS): the navigable cell nearest the room centre, facing the
    heading (of 12) whose frame shows the most object categories (then object pixels, then depth)."""
    g = world.grid
    out: list[tuple[str, Pose]] = []
    cells = np.argwhere(g.navigable)
    if not len(cells):
        return out
    xy = np.stack([g.origin[0] + (cells[:, 1] + 0.5) * g.resolution,
                   g.origin[1] + (cells[:, 0] + 0.5) * g.resolution], 1)
    for room in world.house.rooms[:MAX_VIEWS]:
        x0, y0, x1, y1 = room.rect
        inside = (xy[:, 0] > x0) & (xy[:, 0] < x1) & (xy[:, 1] > y0) & (xy[:, 1] < y1)
        if not inside.any():
            continue
        cand = xy[inside]
        k = int(np.argmin(np.hypot(cand[:, 0] - (x0 + x1) / 2, cand[:, 1] - (y0 + y1) / 2)))
        x, y = float(cand[k, 0]), float(cand[k, 1])
        yaws = [math.pi - i * math.pi / 6 for i in range(12)]
        score = []
        for a in yaws:
            f = world.scene.render(x, y, a, size=probe_size)
            seg = f.seg
            score.append((len(np.unique(seg[seg > 0])), int((seg > 0).sum()), float(f.depth.mean())))
        best = max(range(len(yaws)), key=lambda i: score[i])
        out.append((room.kind, Pose(x, y, yaws[best])))
    return out


def _rect_patch(cx: float, cy: float, hx: float, hy: float, yaw: float, **kw) -> patches.Polygon:
    c, s = math.cos(yaw), math.sin(yaw)
    pts = [(cx + c * u - s * v, cy + s * u + c * v) for u, v in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]
    return patches.Polygon(pts, closed=True, **kw)


def draw_views(world: World, poses: list[tuple[str, Pose]], size: int, path: Path) -> None:
    """Contact sheet: one row per pose with RGB, depth (0-10 m) and segmentation."""
    pal = seg_palette()
    rows = max(len(poses), 1)
    fig, axes = plt.subplots(rows, 3, figsize=(7.5, 2.5 * rows), squeeze=False)
    for r, (kind, pose) in enumerate(poses):
        f = world.observe(pose, size=size)
        seg = pal[np.clip(f.seg, 0, _N_SEG - 1)]
        names = [TARGET_CLASSES[i] for i in np.flatnonzero(world.visible(f))]
        for c, (img, title) in enumerate(((f.rgb, f"{r}: {kind}"), (f.depth, "depth 0-10 m"),
                                          (seg, "seg: " + (", ".join(names) or "no target")))):
            ax = axes[r, c]
            if c == 1:
                ax.imshow(img, cmap="viridis", vmin=0, vmax=10)
            else:
                ax.imshow(img)
            ax.set_title(title, fontsize=7)
            ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def save_topdown_map(house: House, world: World, poses: list[tuple[str, Pose]], path: Path) -> None:
    """`vlv.sim.topdown.save_topdown`: the navigable grid under the plan, view poses as points."""
    pts = np.array([[q.x, q.y] for _, q in poses]).reshape(-1, 2)
    save_topdown(house, path, grid=world.grid, points=pts, values=np.arange(len(pts), dtype=float),
                 title=f"house seed {house.seed}: view poses coloured by index")


def houses_for(args: argparse.Namespace) -> list[House]:
    """The houses the arguments name: the fixture, explicit seeds, or the first n of a split."""
    if args.fixture:
        return [two_room_house()]
    if args.seeds:
        seeds = [int(s) for s in args.seeds.split(",")]
    else:
        seeds = list(split_seeds(args.world_seed, args.split))[: args.n]
    return [generate_house(s, one_finish=args.one_finish) for s in tqdm(seeds, desc="generate houses")]


def main(argv: list[str] | None = None) -> None:
    args = parse_args(list(sys.argv[1:] if argv is None else argv))
    size, out = args.size, args.out
    out.mkdir(parents=True, exist_ok=True)
    for k, house in enumerate(tqdm(houses_for(args), desc="draw houses")):
        with World(house, img_size=size) as world:
            poses = view_poses(world)
            stem = out / f"house_{k}_{house.seed}"
            save_topdown_map(house, world, poses, Path(f"{stem}_map.png"))
            draw_views(world, poses, size, Path(f"{stem}_views.png"))
        print(f"house {k} (seed {house.seed}): {len(house.rooms)} rooms -> {stem}_map.png, {stem}_views.png")


if __name__ == "__main__":
    main()
