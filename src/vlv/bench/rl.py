"""`python -m vlv.bench rl`: environment frames per second during PPO training, 1 and 2 env processes.

scale=small sizes: 64 px RGB-D observations, the first E_train houses of world 0, dense reward,
oracle-stop training, the `rl_rgbd_resnet_dense` policy at its small size (narrow ResNet-18 for RGB,
3-layer CNN for depth, LSTM 128). For each process count it times (a) stepping the vector env with
random actions (the simulator's share) and (b) `RecurrentPPO.learn` over whole rollouts (rendering +
policy inference + PPO updates), and projects the wall time of each Table 1 budget at scale=small.
`--size 32 --frames 8 --env-steps 4 --houses 1 --procs 1` is the smallest run (a budget below one
rollout shortens the rollouts, as in training). The last printed line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from vlv.rl.envs import make_vec_env, split_houses
from vlv.rl.ppo import NavCurves, build_model
from vlv.sim.splits import split_seeds

SMALL_POLICY = {
    "sensors": "rgbd",
    "rgb_encoder": "resnet",
    "rgb_arch": "small",
    "rgb_width": 16,
    "rgb_layers": 4,
    "cnn_dim": 128,
    "features_dim": 128,
    "lstm_hidden": 128,
    "pretrained_path": None,
    "lr": 2.5e-4,
    "n_steps": 128,
    "n_minibatches": 2,
    "n_epochs": 4,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.01,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
    "device": "cpu",
}


def _env_kwargs(n_envs: int, size: int, houses: int) -> list[Mapping[str, Any]]:
    seeds = list(split_seeds(0, "train"))[:houses]
    base = {"img_size": size, "max_steps": 500, "reward": "dense", "allow_stop": False}
    return [{**base, "house_seeds": hs} for hs in split_houses(seeds, n_envs)]


def env_fps(n_envs: int, steps: int, size: int, houses: int) -> float:
    """Frames/s of the vector env alone (random move actions), after the first reset."""
    venv = make_vec_env(_env_kwargs(n_envs, size, houses), n_envs, seed=0)
    try:
        venv.reset()
        rng = np.random.default_rng(0)
        t = time.perf_counter()
        for _ in range(steps):
            venv.step(rng.integers(0, 3, size=n_envs))
        return steps * n_envs / (time.perf_counter() - t)
    finally:
        venv.close()


def train_fps(n_envs: int, frames: int, size: int, houses: int) -> float:
    """Frames/s of RecurrentPPO.learn (two rollouts and their updates, the first rollout excluded)."""
    venv = make_vec_env(_env_kwargs(n_envs, size, houses), n_envs, seed=0)
    try:
        model = build_model(SMALL_POLICY, venv, frames, seed=0)
        with tempfile.TemporaryDirectory() as tmp:
            from stable_baselines3.common.logger import configure

            model.set_logger(configure(str(Path(tmp)), ["csv"]))
            rollout = model.n_steps * n_envs
            model.learn(total_timesteps=rollout, callback=NavCurves())  # warm-up: worlds, allocations
            t = time.perf_counter()
            model.learn(total_timesteps=frames, callback=NavCurves(), reset_num_timesteps=False)
            done = model.num_timesteps - rollout
            return done / (time.perf_counter() - t)
    finally:
        venv.close()


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(prog="python -m vlv.bench rl", description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=64, help="image size in pixels (scale=small: 64)")
    p.add_argument("--frames", type=int, default=512, help="frames timed in PPO training per setting")
    p.add_argument("--env-steps", type=int, default=150, help="vector-env steps timed per setting")
    p.add_argument("--houses", type=int, default=2, help="E_train houses used")
    p.add_argument("--procs", default="1,2", help="comma-separated env process counts to time")
    args = p.parse_args(argv)
    procs = [int(n) for n in args.procs.split(",") if n]
    if not procs or min(procs) < 1 or min(args.env_steps, args.houses) < 1:
        p.error("--procs, --env-steps and --houses must be positive")
    if args.frames < 2 * max(procs):
        p.error(f"--frames {args.frames}: at least 2 per env process ({2 * max(procs)})")
    torch.set_num_threads(1)
    out: dict[str, Any] = {
        "bench": "rl",
        "image_size": args.size,
        "policy": "rgbd resnet(small)+3cnn, lstm 128",
        "torch_threads": 1,
    }
    for n in procs:
        fe = env_fps(n, args.env_steps, args.size, args.houses)
        ft = train_fps(n, args.frames, args.size, args.houses)
        out[f"env_fps_{n}proc"] = round(fe, 1)
        out[f"train_fps_{n}proc"] = round(ft, 1)
        print(f"{n} env process(es): env {fe:.1f} frames/s, PPO training {ft:.1f} frames/s", flush=True)
    best = max(out[f"train_fps_{n}proc"] for n in procs)
    out["hours_per_100k_frames"] = round(1e5 / best / 3600, 2)
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
