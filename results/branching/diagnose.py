"""Q (or V) per action at the branch point's key states for one learner, and its greedy rollouts; plus
the tabular Q* and V^pi on the videos' own transitions. The rows of diagnosis.md:

    PYTHONPATH=src python results/branching/diagnose.py LEARNER GAMMA STEPS [SEED] [JSON OPTIONS]
    e.g. ... dqn 0.99 2000 1 '{"bopts": {"look_prob": 0.1}, "batch": 256}'
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import numpy as np
import torch

from vlv.learn.branching import KINDS, _opts, make_videos, rollout, video_counts
from vlv.learn.branching_world import EAST, NORTH, SOUTH, BranchingWorld
from vlv.learn.datamodule import make_loader
from vlv.learn.fit import build_learner, fit_learner


def train(name: str, gamma: float, steps: int, seed: int, lr: float = 3e-3, tau: float = 0.1, width: int = 4,
          batch: int = 64, bopts: dict[str, Any] | None = None) -> tuple[BranchingWorld, Any, dict[str, Any]]:
    b = {"videos": 200, "mix": [0.5, 0.495, 0.005], "far": 14, "image_size": 14, "look_prob": 0.0,
         "seed": seed, **(bopts or {})}
    opts = _opts({"branching": b})
    opts["gamma"] = gamma
    w = BranchingWorld(far=int(b["far"]), image_size=int(b["image_size"]))
    data, _ = make_videos(w, opts)
    torch.manual_seed(seed)
    learner = build_learner({"name": name, "arch": "small", "width": width, "lr": lr, "gamma": gamma,
                             "tau": tau, "batch_size": batch, "steps": steps}, image_size=w.image_size)
    loader = make_loader(data, batch, steps, 0, seed)
    fit_learner(learner, loader, f"/tmp/branching_diag/{name}_{seed}", steps,
                {"accelerator": "cpu", "enable_progress_bar": False}, logger=False, ckpt_every=steps,
                resume=False)
    return w, learner, opts


def tabular(w: BranchingWorld, opts: dict[str, Any], gamma: float) -> tuple[dict, dict]:
    """Q* (max over the actions the videos take at the next frame) and V^pi, with the clipped backup."""
    rng = np.random.default_rng(int(opts["seed"]))
    counts = video_counts(int(opts["videos"]), list(opts["mix"]))
    trans: dict[tuple, list] = {}
    for kind in KINDS:
        for _ in range(counts[kind]):
            steps = w.video(kind, rng, float(opts["look_prob"]))
            for (s, a), (s2, _) in zip(steps[:-1], steps[1:], strict=True):
                trans.setdefault(s, []).append((a, s2))
    q: dict[tuple, float] = {}
    v: dict[tuple, float] = {}
    for _ in range(200):
        for s, lst in trans.items():
            for a, s2 in lst:
                nxt = max([q.get((s2, b), 0.0) for b, _ in trans.get(s2, [])], default=0.0)
                q[(s, a)] = min(1.0, float(w.goal_at(s2) is not None) + gamma * nxt)
            v[s] = float(np.mean([min(1.0, float(w.goal_at(s2) is not None) + gamma * v.get(s2, 0.0))
                                  for _, s2 in lst]))
    return q, v


def main() -> None:
    name, gamma, steps = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
    seed = int(sys.argv[4]) if len(sys.argv) > 4 else 0
    kw = json.loads(sys.argv[5]) if len(sys.argv) > 5 else {}
    t0 = time.time()
    w, learner, opts = train(name, gamma, steps, seed, **kw)
    print(f"{name} gamma {gamma} steps {steps} seed {seed} {kw} ({time.time() - t0:.0f} s)")
    q_star, v_pi = tabular(w, opts, gamma)
    (bx, by), (nx, ny) = w.branch, w.near
    keys = {"B facing E": (bx, by, EAST), "north (5,8,N)": (bx, by - 1, NORTH),
            "south (5,10,S)": (bx, by + 1, SOUTH), "before N (7,6,E)": (nx - 1, ny, EAST)}
    net = learner.net.eval()
    with torch.no_grad():
        for k, s in keys.items():
            q = net(torch.from_numpy(w.render(s))[None])[0, :, w.goal_class].numpy()
            tab = {a: round(x, 3) for (ss, a), x in q_star.items() if ss == s}
            print(f"{k:18s} net {np.round(q, 3)}  tabular Q* {tab}  V^pi {round(v_pi.get(s, -1), 3)}")
    rng = np.random.default_rng(seed + 1)
    goals = [rollout(w, learner, (*w.starts[int(rng.integers(len(w.starts)))], EAST), 60)["goal"]
             for _ in range(20)]
    print("rollouts", {g: goals.count(g) for g in set(goals)})


if __name__ == "__main__":
    main()
