"""Pictures of evaluated episodes: each re-run serially and drawn with `vlv.nav.viz` (trajectory with
reasoning nodes and short-term goals, the panorama of its most promising node)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from vlv.evaluate.loop import run_episode
from vlv.nav.agents import HierarchicalAgent
from vlv.nav.viz import plot_panorama, plot_trajectory
from vlv.sim.classes import TARGET_CLASSES, class_of


def save_episode_pictures(
    agent_factory: Any,
    episodes: list[Any],
    world_factory: Any,
    out_dir: str | Path,
    stop: str = "oracle",
    max_steps: int = 500,
) -> list[Path]:
    """Re-run `episodes` serially (same seeds, same trajectories as in the evaluation) and draw each:
    trajectory with nodes and goals, and the panorama of its most promising node."""
    if dataclasses.is_dataclass(agent_factory) and hasattr(agent_factory, "keep_images"):
        agent_factory = dataclasses.replace(cast(Any, agent_factory), keep_images=True)  # an instance
    agent = agent_factory()
    if not isinstance(agent, HierarchicalAgent):
        return []  # a step-level policy has no reasoning nodes to draw
    out, paths, worlds = Path(out_dir), [], {}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the evaluation's arithmetic, hence its trajectories
    try:
        for i, ep in enumerate(episodes):
            house = int(ep.house_seed)
            if house not in worlds:
                worlds[house] = world_factory(house)
            world = worlds[house]
            run_episode(agent, world, ep, i, stop=stop, max_steps=max_steps)
            name = f"episode{i:03d}_{TARGET_CLASSES[class_of(ep.target)]}"
            paths.append(plot_trajectory(world, agent, ep.target, out / f"{name}_trajectory.png"))
            if agent.nodes:
                best = max(agent.nodes, key=lambda n: float(np.max(n.values) + np.max(n.dets)))
                if best.rgb is not None:
                    paths.append(plot_panorama(best, ep.target, out / f"{name}_panorama.png"))
    finally:
        torch.set_num_threads(threads)
        for w in worlds.values():
            w.close()
    return paths
