"""Pictures of the branching experiment: each learner's value over the top-down map with its rollouts
(`plot_branching`), and the same side by side from a sweep's runs (`plot_sweep`)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

import numpy as np

from vlv.studies.branching.world import BranchingWorld


def plot_branching(world: BranchingWorld, results: Mapping[str, Mapping[str, Any]], path: str | Path) -> Path:
    """One panel per learner: its value over the top-down map, its rollouts (green: G_near, red: else)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results)
    # at gamma 0.99 every value lies in a narrow band below 1: the colours span the lowest one to 1
    lo = min(float(np.nanmin(np.asarray(r["value_map"], float))) for r in results.values())
    lo = max(0.0, np.floor(lo * 10) / 10)
    fig, axes = plt.subplots(1, len(names), figsize=(2.6 * len(names), 4.2), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        r = results[name]
        im = ax.imshow(np.asarray(r["value_map"], float), cmap="viridis", vmin=lo, vmax=1)
        for ro in r.get("rollouts", []):
            xs, ys = zip(*[(s[0], s[1]) for s in ro["path"]], strict=True)
            ax.plot(xs, ys, color="limegreen" if ro["goal"] == "near" else "red", alpha=0.5, lw=1.5)
        for label, (x, y) in (("S", world.starts[0]), ("B", world.branch), ("G_near", world.near),
                              ("G_far", world.far_goal)):
            ax.annotate(label, (x, y), color="white", fontsize=7, ha="center", va="center")
        bv = r.get("branch_values")
        title = f"{name}: near {r['reach_near']:.2f}"
        if bv:
            title += f"\nf north {bv['north']:.3f} / south {bv['south']:.3f}"
        ax.set_title(title, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(im, ax=axes[0].tolist(), shrink=0.6, label="f(I, c)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_sweep(sweep_dir: str | Path, out: str | Path, seed: int = 0, actions: str | None = None) -> Path:
    """The three learners' value maps and rollouts side by side from a sweep's runs (one seed)."""
    from omegaconf import DictConfig, OmegaConf

    found: dict[str, dict[str, Any]] = {}
    world = None
    for mpath in sorted(Path(sweep_dir).rglob("metrics.json")):
        run, mapf = mpath.parent, mpath.parent / "branching_map.json"
        if not mapf.is_file():
            continue
        mp = json.loads(mapf.read_text())
        cfgf = run / "resolved_config.yaml"  # the pipeline's copy; a bare run_branching has the map's
        run_seed = mp.get("seed",
                          cast(DictConfig, OmegaConf.load(cfgf)).get("seed", 0) if cfgf.is_file() else 0)
        if int(run_seed) != seed:
            continue
        m = json.loads(mpath.read_text())
        if actions is not None and m.get("actions", "true") != actions:
            continue
        world = world or BranchingWorld(far=int(mp["far"]), image_size=int(mp["image_size"]))
        found[m["learner"]] = {**m, "value_map": np.array([[np.nan if x is None else x for x in row]
                                                           for row in mp["value_map"]]),
                               "rollouts": [{"goal": p["goal"], "path": p["path"]} for p in mp["paths"]]}
    if world is None:
        raise FileNotFoundError(f"no branching runs (metrics.json + branching_map.json) at seed {seed} "
                                f"under {sweep_dir}")
    order = [n for n in ("dqn", "td0", "mc") if n in found]
    return plot_branching(world, {n: found[n] for n in order}, out)
