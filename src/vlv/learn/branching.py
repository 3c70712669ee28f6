"""The branching experiment (paper: "Is action pseudo-labeling necessary?", supplementary "Value in
Branching Environment"): Q-learning recovers the optimal value and reaches G_near; TD(0) and Monte
Carlo policy evaluation learn the value of the filming policy and follow the videos to G_far.

    python -m vlv.train +experiment=branching model=td0       # one learner
    python -m vlv.train +sweep=branching                      # dqn, td0, mc

Videos are a 50 / 49.5 / 0.5 % mix of T1 (sub-optimal to G_near), T2 (to G_far) and T3 (optimal to
G_near), labelled with their true actions; at least one T3 video is always included. After training,
agents start at random cells of S and follow the learned value greedily: each move goes to the
neighbouring cell whose arrival view has the highest f(I', c) (the known dynamics of the world turn
the agent towards it), preferring cells it has visited least (never back while a new one is open).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from vlv.learn.branching_world import HEADINGS, BranchingWorld
from vlv.learn.datamodule import VideoQuadruples, make_loader
from vlv.learn.fit import build_learner, fit_learner
from vlv.sim.classes import FORWARD

KINDS = ("T1", "T2", "T3")
DEFAULTS: dict[str, Any] = {
    "videos": 200, "mix": [0.5, 0.495, 0.005], "far": 14, "image_size": 35, "look_prob": 0.1,
    "rollouts": 20, "max_steps": 60, "seed": 0, "num_workers": 0,
}


def _opts(cfg: Mapping[str, Any]) -> dict[str, Any]:
    opts = dict(DEFAULTS)
    opts.update({k: v for k, v in dict(cfg.get("branching") or {}).items() if v is not None})
    mix = [float(m) for m in opts["mix"]]
    if len(mix) != 3 or min(mix) < 0 or abs(sum(mix) - 1.0) > 1e-6:
        raise ValueError(f"branching.mix={mix} is invalid: expected 3 fractions (T1, T2, T3) summing to 1")
    if int(opts["videos"]) < 3:
        raise ValueError(f"branching.videos={opts['videos']} is invalid: expected >= 3")
    return opts


def video_counts(n: int, mix: list[float]) -> dict[str, int]:
    """Videos of each kind: T3 gets round(n * mix[2]) but at least 1; T2 its share; T1 the rest."""
    n3 = max(1, round(n * mix[2])) if mix[2] > 0 else 0
    n2 = round(n * mix[1])
    return {"T1": n - n2 - n3, "T2": n2, "T3": n3}


def make_videos(world: BranchingWorld, opts: Mapping[str, Any]) -> tuple[VideoQuadruples, dict[str, int]]:
    """The video dataset (frames, true actions, rewards) and how many videos of each kind it has."""
    rng = np.random.default_rng(int(opts["seed"]))
    counts = video_counts(int(opts["videos"]), list(opts["mix"]))
    frames, actions, rewards = [], [], []
    cache: dict[tuple, np.ndarray] = {}
    for kind in KINDS:
        for _ in range(counts[kind]):
            steps = world.video(kind, rng, float(opts["look_prob"]))
            states = [s for s, _ in steps]
            for s in states:
                if s not in cache:
                    cache[s] = world.render(s)
            frames.append(np.stack([cache[s] for s in states]))
            actions.append(np.array([a for _, a in steps[:-1]], np.int64))
            rewards.append(np.stack([world.reward(s) for s in states]))
    return VideoQuadruples(frames, actions, rewards, gamma=float(opts.get("gamma", 0.99))), counts


def rollout(world: BranchingWorld, value: Any, start: tuple[int, int, int], max_steps: int) -> dict[str, Any]:
    """Follow the value greedily from `start`; returns the path (states) and the goal reached, if any.

    Each move goes to the neighbouring free cell whose arrival state (the cell, facing the direction of
    the move, as the videos arrive) has the highest f(I', c); the known dynamics turn the agent to face
    it first. The least-visited neighbours come first (unvisited before visited), so a dead end is
    backed out of rather than oscillated in. `max_steps` counts primitive actions (turns and forwards).
    """
    state, path, visits = start, [start], {start[:2]: 1}
    c, used = world.goal_class, 0
    while used < max_steps and not world.goal_at(state):
        x, y, h = state
        moves = [(x + dx, y + dy, d) for d, (dx, dy) in enumerate(HEADINGS) if world.is_free(x + dx, y + dy)]
        if not moves:
            break
        imgs = torch.from_numpy(np.stack([world.render(m) for m in moves]))
        v = value.values(imgs, torch.full((len(moves),), c)).numpy()
        # fewest visits first (unvisited cells before any backtracking), then the highest value
        target = moves[max(range(len(moves)), key=lambda i: (-visits.get(moves[i][:2], 0), v[i]))]
        for a in world.turns_to(h, target[2]) + [FORWARD]:
            state = world.step(state, a)
            path.append(state)
            used += 1
        visits[state[:2]] = visits.get(state[:2], 0) + 1
    return {"path": path, "goal": world.goal_at(state), "actions": used}


def value_map(world: BranchingWorld, value: Any) -> np.ndarray:
    """(H, W) max over the 4 headings of f(I, c) at every free cell (nan on walls)."""
    states = [(x, y, h) for y in range(world.h) for x in range(world.w) if world.free[y, x] for h in range(4)]
    imgs = torch.from_numpy(np.stack([world.render(s) for s in states]))
    v = value.values(imgs, torch.full((len(states),), world.goal_class)).numpy()
    out = np.full((world.h, world.w), np.nan)
    for (x, y, _), vi in zip(states, v, strict=True):
        out[y, x] = vi if np.isnan(out[y, x]) else max(out[y, x], vi)
    return out


def plot_branching(world: BranchingWorld, results: Mapping[str, Mapping[str, Any]], path: str | Path) -> Path:
    """One panel per learner: its value over the top-down map, its rollouts (green: G_near, red: else)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results)
    fig, axes = plt.subplots(1, len(names), figsize=(2.6 * len(names), 4.2), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        r = results[name]
        im = ax.imshow(np.asarray(r["value_map"], float), cmap="viridis", vmin=0, vmax=1)
        for ro in r.get("rollouts", []):
            xs, ys = zip(*[(s[0], s[1]) for s in ro["path"]], strict=True)
            ax.plot(xs, ys, color="limegreen" if ro["goal"] == "near" else "red", alpha=0.5, lw=1.5)
        for label, (x, y) in (("S", world.starts[0]), ("B", world.branch), ("G_near", world.near),
                              ("G_far", world.far_goal)):
            ax.annotate(label, (x, y), color="white", fontsize=7, ha="center", va="center")
        ax.set_title(f"{name}: near {r['reach_near']:.2f}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(im, ax=axes[0].tolist(), shrink=0.6, label="f(I, c)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def train_and_probe(cfg: Mapping[str, Any], out_dir: str | Path) -> dict[str, Any]:
    """Train the learner `cfg.model.name` on branching videos; roll it out; return results (no files)."""
    model_cfg = dict(cfg["model"])
    opts = _opts(cfg)
    opts["gamma"] = float(model_cfg.get("gamma", 0.99))
    world = BranchingWorld(far=int(opts["far"]), image_size=int(opts["image_size"]))
    data, counts = make_videos(world, opts)
    torch.manual_seed(int(opts["seed"]))
    learner = build_learner(model_cfg, image_size=world.image_size)
    steps, batch = int(model_cfg.get("steps", 1000)), int(model_cfg.get("batch_size", 32))
    loader = make_loader(data, batch, steps, int(opts["num_workers"]), int(opts["seed"]))
    trainer_cfg = dict(cfg.get("trainer") or {})
    trainer_cfg.setdefault("accelerator", "cpu")
    ckpt = fit_learner(learner, loader, Path(out_dir) / f"branching_{model_cfg['name']}", steps, trainer_cfg,
                       logger=False, ckpt_every=max(steps, 1), resume=False)
    from vlv.learn.value_fn import load_value_function

    value = load_value_function(ckpt)
    rng = np.random.default_rng(int(opts["seed"]) + 1)
    rollouts = []
    desc = f"branching rollouts ({model_cfg['name']})"
    for _ in tqdm(range(int(opts["rollouts"])), desc=desc, leave=False):
        start = (*world.starts[int(rng.integers(len(world.starts)))], 1)
        rollouts.append(rollout(world, value, start, int(opts["max_steps"])))
    n = max(len(rollouts), 1)
    return {
        "learner": str(model_cfg["name"]),
        "reach_near": sum(r["goal"] == "near" for r in rollouts) / n,
        "reach_far": sum(r["goal"] == "far" for r in rollouts) / n,
        "videos": counts, "quadruples": len(data), "steps": steps,
        "value_map": value_map(world, value), "rollouts": rollouts, "world": world,
    }


def _write_json(path: Path, obj: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(obj, indent=2))
    os.replace(tmp, path)


def run_branching(cfg: Mapping[str, Any], out_dir: str | Path) -> dict[str, Any]:
    """Train `cfg.model.name` (dqn, td0 or mc) in the branching world; write metrics.json and branching.png.

    metrics.json: {"learner", "reach_near", "reach_far", "videos", "quadruples", "steps"}.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    r = train_and_probe(cfg, out_dir)
    plot_branching(r["world"], {r["learner"]: r}, out_dir / "branching.png")
    metrics = {k: r[k] for k in ("learner", "reach_near", "reach_far", "videos", "quadruples", "steps")}
    _write_json(out_dir / "metrics.json", metrics)
    return metrics


def compare_branching(cfg: Mapping[str, Any], out_dir: str | Path,
                      learners: tuple[str, ...] = ("dqn", "td0", "mc"),
                      model_cfgs: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, dict[str, Any]]:
    """All three learners in one process, drawn side by side as in the paper's figure.

    `model_cfgs[name]` replaces `cfg.model` for that learner (default: cfg.model with name changed).
    Writes `<out_dir>/branching.png` and `<out_dir>/branching_metrics.json`.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results = {}
    for name in learners:
        mcfg = dict((model_cfgs or {}).get(name) or {**dict(cfg["model"]), "name": name})
        results[name] = train_and_probe({**dict(cfg), "model": mcfg}, out_dir)
    world = next(iter(results.values()))["world"]
    plot_branching(world, results, out_dir / "branching.png")
    metrics = {n: {k: r[k] for k in ("learner", "reach_near", "reach_far", "videos", "quadruples", "steps")}
               for n, r in results.items()}
    _write_json(out_dir / "branching_metrics.json", metrics)
    return metrics


def main(argv: list[str] | None = None) -> dict[str, dict[str, Any]]:
    """`python -m vlv.learn.branching [hydra overrides]`: dqn, td0 and mc side by side in one process.

    Composes `train.yaml` with `+experiment=branching` (plus the overrides) and writes the figure and
    metrics to `outputs/branching` (or `paths.output_dir`).
    """
    import sys

    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from vlv.pipeline.stages import CONF_DIR

    overrides = list(sys.argv[1:] if argv is None else argv)
    cfgs = {}
    for name in ("dqn", "td0", "mc"):
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose("train", overrides=["+experiment=branching", *overrides, f"model={name}"])
        cfgs[name] = OmegaConf.to_container(cfg, resolve=False)
        cfgs[name]["model"] = OmegaConf.to_container(cfg.model, resolve=True)
        cfgs[name]["branching"] = OmegaConf.to_container(cfg.branching, resolve=True)
    base = cfgs["dqn"]
    out = OmegaConf.select(OmegaConf.create(base), "paths.output_dir", default=None) or "outputs/branching"
    metrics = compare_branching({"model": base["model"], "branching": base["branching"],
                                 "trainer": base.get("trainer", {})}, out,
                                model_cfgs={n: c["model"] for n, c in cfgs.items()})
    print(json.dumps(metrics))
    return metrics


if __name__ == "__main__":
    main()
