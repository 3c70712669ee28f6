"""`python -m vlv.bench nav`: ObjectGoal evaluation throughput at scale=small sizes.

One generated E_test house, 64 px images, 500 steps per episode, Oracle and Policy Stop in one run
(stop=both), the VLV agent (`conf/nav/vlv.yaml`, l = 1, 1, 1). The value function is the scale=small
QNet architecture with random weights (timing only: its values are meaningless, the cost is the real one); the
detector reads the true segmentation (its cost is not the learned detector's). Reports episodes per
minute with 1 and 2 worker processes, the share of step time spent rendering, mapping, planning,
in value inference and in detection (perf_counter accumulators), and the projected wall time of a
1075-episode paper evaluation with 2 workers at these sizes (from the in-episode time; other
processes on the machine inflate it). `--workers 1` skips the 2-worker round (and its projection);
`--episodes 1 --max-steps 20 --workers 1` is the smallest run. The last printed line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial
from typing import Any, cast

import numpy as np
import torch

from vlv.evaluate.loop import run_episodes
from vlv.evaluate.runner import HouseWorlds
from vlv.learn.nets import QNet
from vlv.nav.agents import HierarchicalAgent
from vlv.nav.oracle_values import TrueDetector
from vlv.paths import CONF_DIR
from vlv.sim.episodes import sample_episodes
from vlv.sim.splits import make_split

PAPER_EPISODES = 1075


class QNetValues:
    """max_a Q(I, a, c) of a randomly initialised scale=small QNet: the real inference cost."""

    views = 1

    def __init__(self, image_size: int = 64) -> None:
        torch.manual_seed(0)
        self.net = QNet(arch="small", image_size=image_size).eval()

    def values(self, images: torch.Tensor, classes: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            q = self.net(images)  # (B, 3, 5)
        return q.max(dim=1).values.gather(1, classes.view(-1, 1)).squeeze(1)


def nav_config(name: str = "vlv") -> dict[str, Any]:
    """`conf/nav/<name>.yaml` composed as `vlv.train` composes it (typed schema, `_target_` NavParams),
    as a plain dict: what `HierarchicalAgent` builds its settings from."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=[f"nav={name}"])
    return cast(dict[str, Any], OmegaConf.to_container(cfg.nav, resolve=True))


def _shares(results: list[Any]) -> dict[str, float]:
    tot: dict[str, float] = {}
    for r in results:
        for k, v in r.timers.items():
            tot[k] = tot.get(k, 0.0) + v
    step = tot.get("rendering", 0.0) + tot.get("agent", 0.0)
    parts = {k: tot.get(k, 0.0) for k in ("rendering", "mapping", "planning", "values", "detection")}
    parts["other"] = max(step - sum(parts.values()), 0.0)
    return {f"share_{k}": round(v / step, 3) if step else 0.0 for k, v in parts.items()}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="python -m vlv.bench nav", description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=4, help="episodes per worker setting")
    ap.add_argument("--max-steps", type=int, default=500)
    ap.add_argument("--image-size", type=int, default=64)
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts to time (1 first)")
    args = ap.parse_args(argv)
    worker_counts = [int(w) for w in args.workers.split(",") if w]
    if not worker_counts or worker_counts[0] != 1 or any(w < 1 for w in worker_counts):
        ap.error(f"--workers {args.workers!r}: a comma-separated list of counts starting with 1 (e.g. 1,2)")
    if args.episodes < 1 or args.max_steps < 1:
        ap.error("--episodes and --max-steps must be at least 1")

    house = make_split(0, "test", 1)[0]
    episodes = sample_episodes([house], args.episodes, seed=0, split="test")
    worlds = HouseWorlds(args.image_size, houses={house.seed: house})
    factory = partial(
        HierarchicalAgent,
        QNetValues(args.image_size),
        TrueDetector(),
        nav_config("vlv"),
        {"thresholds": 1.0},
    )
    out: dict[str, Any] = {
        "bench": "nav",
        "image_size": args.image_size,
        "max_steps": args.max_steps,
        "episodes": args.episodes,
    }
    for workers in worker_counts:
        t0 = time.perf_counter()
        res = run_episodes(
            factory,
            episodes,
            worlds,
            workers=workers,
            stop="both",
            max_steps=args.max_steps,
            desc=f"bench nav ({workers} worker{'s' * (workers > 1)})",
        )
        wall = time.perf_counter() - t0
        steps = sum(r.steps for r in res)
        out[f"episodes_per_min_{workers}w"] = round(60.0 * len(res) / wall, 2)
        out[f"steps_per_s_{workers}w"] = round(steps / wall, 1)
        # time inside episodes (rendering + agent), without process start-up: tells contention from overhead
        out[f"episode_s_{workers}w"] = round(
            float(np.mean([r.timers.get("rendering", 0.0) + r.timers.get("agent", 0.0) for r in res])), 2
        )
        out[f"wall_s_{workers}w"] = round(wall, 1)
        if workers == 1:
            out.update(_shares(res))
            out["mean_steps"] = float(np.mean([r.steps for r in res]))
            # stop="both": every episode has its oracle-stop outcome
            oracle = [cast(dict[str, Any], r.oracle_stop) for r in res]
            out["oracle_success"] = float(np.mean([o["success"] for o in oracle]))
    # 1075 episodes split over 2 workers at the in-episode time measured with 2 running at once
    # (start-up, ~once per worker, is negligible at that length); "_free" if both cores were idle
    if "episode_s_2w" in out:
        out["projected_paper_eval_h_2w"] = round(PAPER_EPISODES / 2 * out["episode_s_2w"] / 3600.0, 2)
    out["projected_paper_eval_h_2w_free"] = round(PAPER_EPISODES / 2 * out["episode_s_1w"] / 3600.0, 2)
    out["share_mapping_planning"] = round(out["share_mapping"] + out["share_planning"], 3)
    print(f"mapping + planning share of a navigation step (1 worker): {out['share_mapping_planning']:.3f}")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
