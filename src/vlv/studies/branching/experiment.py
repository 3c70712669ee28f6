"""The branching experiment (paper: "Is action pseudo-labeling necessary?", supplementary "Value in
Branching Environment"): Q-learning recovers the optimal value and reaches G_near; TD(0) and Monte
Carlo policy evaluation learn the value of the filming policy and follow the videos to G_far.

    python -m vlv.train +experiment=branching model=td0       # one learner
    python -m vlv.train +sweep=branching                      # dqn, td0, mc

Videos are a 50 / 49.5 / 0.5 % mix of T1 (sub-optimal to G_near), T2 (to G_far) and T3 (optimal to
G_near); at least one T3 video is always included. `branching.actions=true` labels them with the true
actions; `branching.actions=pseudo` with the actions an inverse model psi predicts from consecutive
frames (the paper's setting), psi trained on random-action interaction in the same world;
`branching.actions=latent` with K latent actions learnt from the videos alone (`vlv.labels.latent`, LAQ;
`branching.latent.k`), no interaction at all, and Q-learning over the latents. After training,
agents start at random cells of S and follow the learned value greedily: each move goes to the
neighbouring cell whose arrival view has the highest f(I', c) (the known dynamics of the world turn
the agent towards it), preferring cells it has visited least (never back while a new one is open).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
from tqdm import tqdm

from vlv.labels.inverse import build_inverse, predict_actions
from vlv.labels.latent import assign_latents, build_latent, compact_codes, fit_latent
from vlv.labels.refinement import refinement
from vlv.learn.datamodule import VideoQuadruples, make_loader
from vlv.learn.fit import build_learner, fit_learner
from vlv.learn.value_fn import LEARNERS, load_value_function
from vlv.paths import CONF_DIR
from vlv.sim.classes import FORWARD, NUM_MOVE_ACTIONS
from vlv.studies.branching.plots import plot_branching, plot_sweep
from vlv.studies.branching.world import EAST, HEADINGS, NORTH, SOUTH, BranchingWorld

KINDS = ("T1", "T2", "T3")
ACTION_SOURCES = ("true", "pseudo", "latent")
DEFAULTS: dict[str, Any] = {
    "videos": 200, "mix": [0.5, 0.495, 0.005], "far": 14, "image_size": 35, "look_prob": 0.1,
    "rollouts": 20, "max_steps": 60, "seed": 0, "num_workers": 0, "actions": "true", "inverse": {},
    "latent": {},
}
# psi for the branching world: the project's InverseModel, narrowed for 14-35 px images of a few
# hundred states (one ResNet stage keeps a 4 x 4 map at 14 px, so a one-cell shift stays visible)
INVERSE_DEFAULTS: dict[str, Any] = {
    "episodes": 200, "length": 30, "val_fraction": 0.2, "steps": 600, "batch": 64,
    "trunk_layers": 1, "width": 16, "conv_channels": 32, "fc_hidden": 64, "pool": 4, "lr": 1e-3,
    "weight_decay": 1e-4,
}
# the latent action model for the branching world (vlv.labels.latent): 7 x 7 cells pooled to one pixel each
LATENT_DEFAULTS: dict[str, Any] = {
    "k": 8, "target_size": 7, "steps": 1000, "batch": 128, "eps": 0.05, "restart_every": 100,
    "restart_ratio": 0.5, "init_noise": 1.0, "lr": 1e-2,
}


def _opts(cfg: Mapping[str, Any]) -> dict[str, Any]:
    opts = dict(DEFAULTS)
    opts.update({k: v for k, v in dict(cfg.get("branching") or {}).items() if v is not None})
    mix = [float(m) for m in opts["mix"]]
    if len(mix) != 3 or min(mix) < 0 or abs(sum(mix) - 1.0) > 1e-6:
        raise ValueError(f"branching.mix={mix} is invalid: expected 3 fractions (T1, T2, T3) summing to 1")
    if int(opts["videos"]) < 3:
        raise ValueError(f"branching.videos={opts['videos']} is invalid: expected >= 3")
    opts["actions"] = str(opts["actions"]).lower()  # YAML reads a bare `true` as a boolean
    if opts["actions"] not in ACTION_SOURCES:
        raise ValueError(f"branching.actions={opts['actions']!r} is invalid: expected {ACTION_SOURCES}")
    opts["inverse"] = {**INVERSE_DEFAULTS, **dict(opts.get("inverse") or {})}
    opts["latent"] = {**LATENT_DEFAULTS, **dict(opts.get("latent") or {})}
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
    return VideoQuadruples(frames, actions, rewards, gamma=float(opts["gamma"])), counts


def interaction(world: BranchingWorld, episodes: int, length: int,
                rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random-action interaction with true labels: [(frames (T+1, 3, S, S) uint8, actions (T,))] per episode.

    Each episode starts at a random free cell and heading and takes `length` uniformly random moves
    (a FORWARD into a wall leaves the view unchanged, as the robot's bump does).
    """
    free = [(x, y) for y in range(world.h) for x in range(world.w) if world.free[y, x]]
    cache: dict[tuple, np.ndarray] = {}
    out = []
    for _ in range(int(episodes)):
        x, y = free[int(rng.integers(len(free)))]
        state = (x, y, int(rng.integers(4)))
        states, actions = [state], rng.integers(0, NUM_MOVE_ACTIONS, size=int(length))
        for a in actions:
            state = world.step(state, int(a))
            states.append(state)
        for st in states:
            if st not in cache:
                cache[st] = world.render(st)
        out.append((np.stack([cache[st] for st in states]), actions.astype(np.int64)))
    return out


def _pairs(episodes: list[tuple[np.ndarray, np.ndarray]]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    obs = torch.from_numpy(np.concatenate([f[:-1] for f, _ in episodes]))
    nxt = torch.from_numpy(np.concatenate([f[1:] for f, _ in episodes]))
    return obs, nxt, torch.from_numpy(np.concatenate([a for _, a in episodes]))


def train_branching_inverse(world: BranchingWorld, opts: Mapping[str, Any]) -> tuple[Any, dict[str, Any]]:
    """psi trained on random-action interaction in the branching world; held-out episodes for accuracy.

    The model is `vlv.labels.inverse.InverseModel` (`branching.inverse` sets its sizes). Returns the
    model (eval mode) and {"val_acc", "train_pairs", "val_pairs", "steps"}.
    """
    icfg = dict(opts["inverse"])
    seed = int(opts["seed"])
    rng = np.random.default_rng(seed + 1000)  # not the videos' stream: interaction is a separate dataset
    episodes = interaction(world, int(icfg["episodes"]), int(icfg["length"]), rng)
    n_val = min(len(episodes) - 1, max(1, round(float(icfg["val_fraction"]) * len(episodes))))
    train_obs, train_next, train_act = _pairs(episodes[n_val:])   # whole episodes held out
    val_obs, val_next, val_act = _pairs(episodes[:n_val])
    torch.manual_seed(seed)
    model = build_inverse(icfg)
    opt = model.configure_optimizers()
    batch = int(icfg["batch"])
    model.train()
    for _ in range(int(icfg["steps"])):
        idx = torch.randint(len(train_act), (batch,))
        loss, _ = model._step({"obs": train_obs[idx], "next_obs": train_next[idx], "action": train_act[idx]})
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    with torch.no_grad():
        pred = torch.cat([model(val_obs[i:i + 512], val_next[i:i + 512]).argmax(1)
                          for i in range(0, len(val_act), 512)])
    acc = float((pred == val_act).float().mean())
    return model, {"val_acc": acc, "train_pairs": len(train_act), "val_pairs": len(val_act),
                   "steps": int(icfg["steps"])}


def pseudo_label(data: VideoQuadruples, model: Any) -> float:
    """Replace the videos' actions by psi's predictions in place; returns their accuracy vs the true ones."""
    right = total = 0
    for i, frames in enumerate(data.frames):
        pred, _ = predict_actions(model, frames[:-1], frames[1:])
        pred_t = torch.from_numpy(pred)
        right += int((pred_t == data.actions[i]).sum())
        total += len(pred_t)
        data.actions[i] = pred_t
    return right / max(total, 1)


def latent_label(data: VideoQuadruples, opts: Mapping[str, Any]) -> dict[str, Any]:
    """Learn latent actions from the videos' own frames (no interaction, no actions read) and replace the
    videos' actions by them in place (the codes used, numbered by frequency: `compact_codes`).

    Returns {"k", "n_actions" (the latents used), "train_seconds", "restarts", "refinement"}: the
    refinement of the true actions by the latents (`vlv.labels.refinement`), measured on every transition.
    """
    lcfg = dict(opts["latent"])
    seed = int(opts["seed"])
    torch.manual_seed(seed + 2000)  # not psi's or the learner's stream
    model = build_latent(lcfg)
    seconds = fit_latent(model, data, int(lcfg["steps"]), int(lcfg["batch"]), seed + 2000)
    true = [a.clone() for a in data.actions]
    codes = [assign_latents(model, f[:-1], f[1:])[0] for f in data.frames]
    flat, order = compact_codes(np.concatenate(codes), model.k)
    ends = np.cumsum([len(c) for c in codes])[:-1]
    for i, labels in enumerate(np.split(flat, ends)):
        data.actions[i] = torch.from_numpy(labels)
    ref = refinement(torch.cat(true).numpy(), flat, NUM_MOVE_ACTIONS, len(order))
    return {"k": model.k, "n_actions": len(order), "train_seconds": round(seconds, 1),
            "restarts": model.restarts, "refinement": ref}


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


def branch_values(world: BranchingWorld, value: Any) -> dict[str, Any]:
    """What the greedy rollout compares at B: f(I', c) of arriving north (towards G_near) and south
    (towards G_far), and each action's Q at B facing east (as the videos arrive; 1 entry for V nets)."""
    bx, by = world.branch
    states = [(bx, by - 1, NORTH), (bx, by + 1, SOUTH), (bx, by, EAST)]
    imgs = torch.from_numpy(np.stack([world.render(s) for s in states]))
    v = value.values(imgs, torch.full((len(states),), world.goal_class)).numpy()
    with torch.no_grad():
        q = value.learner.net(imgs[2:]).float()[0, :, world.goal_class].numpy()
    return {"north": round(float(v[0]), 4), "south": round(float(v[1]), 4),
            "q_at_b": [round(float(x), 4) for x in q]}


def train_and_probe(cfg: Mapping[str, Any], out_dir: str | Path) -> dict[str, Any]:
    """Train the learner `cfg.model.name` on branching videos; roll it out; return results (no files)."""
    model_cfg = dict(cfg["model"])
    opts = _opts(cfg)
    opts["gamma"] = float(model_cfg["gamma"])
    world = BranchingWorld(far=int(opts["far"]), image_size=int(opts["image_size"]))
    data, counts = make_videos(world, opts)
    labels: dict[str, Any] = {"actions": opts["actions"]}
    if opts["actions"] == "pseudo":
        psi, inv_metrics = train_branching_inverse(world, opts)
        labels["inverse"] = inv_metrics
        labels["pseudo_label_acc"] = pseudo_label(data, psi)
    if opts["actions"] == "latent":
        labels["latent"] = latent_label(data, opts)
        if model_cfg["name"] == "dqn":   # a Q head per latent; td0 and mc ignore the actions
            model_cfg["n_actions"] = labels["latent"]["n_actions"]
    torch.manual_seed(int(opts["seed"]))
    learner = build_learner(model_cfg, image_size=world.image_size)
    steps, batch = int(model_cfg["steps"]), int(model_cfg["batch_size"])
    loader = make_loader(data, batch, steps, int(opts["num_workers"]), int(opts["seed"]))
    trainer_cfg = dict(cfg.get("trainer") or {})
    trainer_cfg.setdefault("accelerator", "cpu")
    ckpt = fit_learner(learner, loader, Path(out_dir) / f"branching_{model_cfg['name']}", steps, trainer_cfg,
                       logger=False, ckpt_every=max(steps, 1), resume=False)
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
        "videos": counts, "quadruples": len(data), "steps": steps, **labels,
        "branch_values": branch_values(world, value),
        "value_map": value_map(world, value), "rollouts": rollouts, "world": world,
    }


METRIC_KEYS = ("learner", "reach_near", "reach_far", "videos", "quadruples", "steps", "actions",
               "branch_values", "inverse", "pseudo_label_acc", "latent")


def _write_json(path: Path, obj: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(obj, indent=2))
    os.replace(tmp, path)


def run_branching(cfg: Mapping[str, Any], out_dir: str | Path) -> dict[str, Any]:
    """Train `cfg.model.name` (dqn, td0 or mc) in the branching world; write metrics.json and branching.png.

    metrics.json: {"learner", "reach_near", "reach_far", "videos", "quadruples", "steps", "actions",
    "branch_values"} (+ "inverse", "pseudo_label_acc" with pseudo labels, "latent" with latent actions).
    branching_map.json: the value map and rollout paths, for `plot_sweep`.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    r = train_and_probe(cfg, out_dir)
    plot_branching(r["world"], {r["learner"]: r}, out_dir / "branching.png")
    metrics = {k: r[k] for k in METRIC_KEYS if k in r}
    _write_json(out_dir / "metrics.json", metrics)
    vm = np.asarray(r["value_map"], float)
    _write_json(out_dir / "branching_map.json", {
        "value_map": [[None if np.isnan(x) else round(float(x), 4) for x in row] for row in vm],
        "paths": [{"goal": ro["goal"], "path": [list(st[:2]) for st in ro["path"]]} for ro in r["rollouts"]],
        "far": int(r["world"].far), "image_size": int(r["world"].image_size),
        "seed": int(_opts(cfg)["seed"])})
    return metrics


def with_learner(model_cfg: Mapping[str, Any], name: str) -> dict[str, Any]:
    """`model_cfg` (the branching nets' sizes and rates) for another value learner: its name and the
    class it builds (`_target_`) change, nothing else."""
    cls = LEARNERS[name]
    return {**dict(model_cfg), "name": name, "_target_": f"{cls.__module__}.{cls.__qualname__}"}


def compare_branching(cfg: Mapping[str, Any], out_dir: str | Path,
                      learners: tuple[str, ...] = ("dqn", "td0", "mc"),
                      model_cfgs: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, dict[str, Any]]:
    """All three learners in one process, drawn side by side as in the paper's figure.

    `model_cfgs[name]` replaces `cfg.model` for that learner (default: `with_learner(cfg.model, name)`).
    Writes `<out_dir>/branching.png` and `<out_dir>/branching_metrics.json`.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results = {}
    for name in learners:
        mcfg = dict((model_cfgs or {}).get(name) or with_learner(cfg["model"], name))
        results[name] = train_and_probe({**dict(cfg), "model": mcfg}, out_dir)
    world = next(iter(results.values()))["world"]
    plot_branching(world, results, out_dir / "branching.png")
    metrics = {n: {k: r[k] for k in METRIC_KEYS if k in r} for n, r in results.items()}
    _write_json(out_dir / "branching_metrics.json", metrics)
    return metrics


def main(argv: list[str] | None = None) -> dict[str, dict[str, Any]]:
    """`python -m vlv.studies.branching [hydra overrides]`: dqn, td0 and mc side by side in one process.

    Composes `train.yaml` with `+experiment=branching` (plus the overrides) and writes the figure and
    metrics to `outputs/branching` (or `paths.output_dir`).
    """
    import sys

    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    overrides = list(sys.argv[1:] if argv is None else argv)
    if overrides[:1] == ["figure"]:  # figure SWEEP_DIR OUT [SEED] [ACTIONS]: the sweep's value maps
        args = overrides[1:]
        print(plot_sweep(args[0], args[1], int(args[2]) if len(args) > 2 else 0,
                         args[3] if len(args) > 3 else None))
        return {}
    cfgs: dict[str, dict[str, Any]] = {}
    for name in ("dqn", "td0", "mc"):
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose("train", overrides=["+experiment=branching", *overrides, f"model={name}"])
        cfgs[name] = cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=False))
        cfgs[name]["model"] = OmegaConf.to_container(cfg.model, resolve=True)
        cfgs[name]["branching"] = OmegaConf.to_container(cfg.branching, resolve=True)
    base = cfgs["dqn"]
    out = OmegaConf.select(OmegaConf.create(base), "paths.output_dir", default=None) or "outputs/branching"
    metrics = compare_branching({"model": base["model"], "branching": base["branching"],
                                 "trainer": base.get("trainer", {})}, out,
                                model_cfgs={n: c["model"] for n, c in cfgs.items()})
    print(json.dumps(metrics))
    return metrics
