"""PPO training of the recurrent navigation policy with sb3-contrib's `RecurrentPPO` (not a new PPO).

    houses (E_train, or E_train + E_video) --> n_envs ObjectNavEnv copies (sparse | dense reward)
        --> RecurrentPPO(MultiInputLstmPolicy, NavEncoder features) for `frames` env steps
        --> out/ppo.zip (+ out/ppo.json: frames, sensors, image size, last training success/SPL)

Hyper-parameters follow Habitat's PPO baseline (rollouts of 128 steps, 4 epochs, 2 minibatches,
lr 2.5e-4, clip 0.2, entropy 0.01, gamma 0.99, GAE 0.95). Training curves go to the run's loggers
(Lightning-style: `log_metrics(dict, step)` with step = frames so far): `nav/success` and `nav/spl`
of the episodes finished in each rollout, the episode return, and PPO's own losses.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import CSVOutputFormat, KVWriter, Logger
from tqdm import tqdm

from vlv.fileio import file_sha256, write_atomic
from vlv.rl.bc_init import init_from_bc
from vlv.rl.envs import make_vec_env, split_houses
from vlv.rl.policy import policy_kwargs
from vlv.schema import plain
from vlv.sim.sim_config import SimConfig
from vlv.sim.splits import split_seeds
from vlv.threads import capped_threads

log = logging.getLogger("vlv.rl")
MODEL_FILE = "ppo.zip"
META_FILE = "ppo.json"
PPO_KEYS = (
    "lr",
    "n_steps",
    "n_minibatches",
    "n_epochs",
    "gamma",
    "gae_lambda",
    "clip_range",
    "ent_coef",
    "vf_coef",
    "max_grad_norm",
)
ENV_SPLITS = ("train", "video")


class LoggerWriter(KVWriter):
    """Forwards SB3's logged scalars to Lightning-style loggers (`log_metrics(metrics, step)`)."""

    def __init__(self, loggers: Sequence[Any]) -> None:
        self.loggers = list(loggers)

    def write(self, key_values: dict[str, Any], key_excluded: dict[str, Any], step: int = 0) -> None:
        metrics = {
            k: float(v)
            for k, v in key_values.items()
            if isinstance(v, (int, float, np.number)) and not isinstance(v, bool) and math.isfinite(float(v))
        }
        if metrics:
            for lg in self.loggers:
                lg.log_metrics(metrics, step=int(step))

    def close(self) -> None:
        for lg in self.loggers:
            lg.save()


class NavCurves(BaseCallback):
    """Success and SPL of the training episodes that ended in each rollout, against frames."""

    def __init__(self) -> None:
        super().__init__()
        self._done: list[dict[str, float]] = []
        self._returns: list[float] = []
        self.history: list[dict[str, float]] = []

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "nav" in info:
                self._done.append(info["nav"])
                self._returns.append(float(info["episode"]["r"]))
        return True

    def _on_rollout_end(self) -> None:
        self.logger.record("nav/frames", self.num_timesteps)
        if not self._done:
            return
        row = {
            "frames": float(self.num_timesteps),
            "episodes": float(len(self._done)),
            "success": float(np.mean([d["success"] for d in self._done])),
            "spl": float(np.mean([d["spl"] for d in self._done])),
            "return": float(np.mean(self._returns)) if self._returns else 0.0,
        }
        for k in ("success", "spl", "return", "episodes"):
            self.logger.record(f"nav/{k}", row[k])
        self.history.append(row)
        self._done, self._returns = [], []


class FrameBar(BaseCallback):
    """A tqdm bar over environment frames."""

    def __init__(self, total: int) -> None:
        super().__init__()
        self.total = int(total)

    def _on_training_start(self) -> None:
        self.bar = tqdm(total=self.total, desc="ppo", unit="frame")

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


def _ppo_args(model_cfg: Mapping[str, Any], n_envs: int, frames: int) -> dict[str, Any]:
    missing = [k for k in PPO_KEYS if k not in model_cfg]
    if missing:
        raise ValueError(f"model config lacks PPO keys {missing} (see conf/model/ppo.yaml)")
    n_steps = int(model_cfg["n_steps"])
    if n_steps * n_envs > frames:  # a budget below one rollout: shorter rollouts, same budget
        n_steps = max(2, frames // n_envs)
        log.info("frame budget %d < one rollout: n_steps set to %d", frames, n_steps)
    n_mb = int(model_cfg["n_minibatches"])
    if n_mb < 1:
        raise ValueError(f"model.n_minibatches must be >= 1, got {n_mb}")
    return {
        "learning_rate": float(model_cfg["lr"]),
        "n_steps": n_steps,
        "batch_size": max(1, n_steps * n_envs // n_mb),
        "n_epochs": int(model_cfg["n_epochs"]),
        "gamma": float(model_cfg["gamma"]),
        "gae_lambda": float(model_cfg["gae_lambda"]),
        "clip_range": float(model_cfg["clip_range"]),
        "ent_coef": float(model_cfg["ent_coef"]),
        "vf_coef": float(model_cfg["vf_coef"]),
        "max_grad_norm": float(model_cfg["max_grad_norm"]),
    }


def build_model(model_cfg: Mapping[str, Any], venv: Any, frames: int, seed: int = 0) -> Any:
    """A RecurrentPPO (MultiInputLstmPolicy with `NavEncoder`) on `venv`, sized for `frames`."""
    from sb3_contrib import RecurrentPPO

    return RecurrentPPO(
        "MultiInputLstmPolicy",
        venv,
        policy_kwargs=policy_kwargs(model_cfg),
        seed=int(seed),
        device=str(model_cfg["device"]),
        verbose=0,
        **_ppo_args(model_cfg, venv.num_envs, frames),
    )


def train_ppo(
    model_cfg: Mapping[str, Any],
    env_kwargs: Mapping[str, Any] | list[Mapping[str, Any]],
    out: Path,
    frames: int,
    loggers: Sequence[Any] = (),
    bc_ckpt: Path | None = None,
    n_envs: int = 1,
    seed: int = 0,
    progress: bool = True,
) -> Path:
    """Train for `frames` environment steps (rounded up to whole rollouts); returns out/ppo.zip.

    `env_kwargs`: `ObjectNavEnv` arguments (one mapping, or one per env); `bc_ckpt`: a BC checkpoint
    whose encoder initialises the policy (`vlv.rl.bc_init`).
    """
    frames = int(frames)
    if frames < 2 * n_envs:
        raise ValueError(f"model.frames must be >= 2 * n_envs = {2 * n_envs}, got {frames}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    venv = make_vec_env(env_kwargs, n_envs, seed)
    try:
        model = build_model(model_cfg, venv, frames, seed)
        bc_info = None
        if bc_ckpt is not None:
            bc_info = init_from_bc(model, bc_ckpt)
        writer = LoggerWriter(loggers)
        model.set_logger(
            Logger(folder=str(out), output_formats=[writer, CSVOutputFormat(str(out / "progress.csv"))])
        )
        curves = NavCurves()
        callbacks: list[BaseCallback] = [curves] + ([FrameBar(frames)] if progress else [])
        with capped_threads():  # a second job or the env processes on the same cores (vlv.threads)
            model.learn(total_timesteps=frames, callback=CallbackList(callbacks), log_interval=1)
        model.logger.close()
        for lg in loggers:
            lg.finalize("success")
        path, tmp = out / MODEL_FILE, out / f".{MODEL_FILE}.tmp.zip"
        model.save(tmp)  # temporary name, then rename: a crash never leaves a complete-looking model
        os.replace(tmp, path)
        first = env_kwargs[0] if isinstance(env_kwargs, list) else env_kwargs
        meta = {
            "frames": int(model.num_timesteps),
            "budget": frames,
            "n_envs": int(n_envs),
            "seed": int(seed),
            "image_size": int(first.get("img_size", 64)),
            "allow_stop": bool(first.get("allow_stop", True)),
            "reward": str(first.get("reward", "sparse")),
            "n_actions": int(model.action_space.n),
            "model": {
                k: v for k, v in model_cfg.items() if isinstance(v, (int, float, str, bool, type(None)))
            },
            "bc_init": bc_info,
            "curve": curves.history,
            "sha256": file_sha256(path),  # checked by vlv.rl.agent.load_ppo before it unpickles anything
        }
        write_atomic(out / META_FILE, json.dumps(meta, indent=1))
    finally:
        venv.close()
    return path


def stage_house_seeds(cfg: DictConfig) -> list[int]:
    """House seeds of the model's training environments: the first `scale.houses.<split>` houses of
    each split in `model.env_splits` (E_train, or E_train + E_video)."""
    splits, world_seed = list(plain(cfg, "model.env_splits")), SimConfig.of(cfg.sim).world_seed
    seeds: list[int] = []
    for split in splits:
        if split not in ENV_SPLITS:
            raise ValueError(f"model.env_splits holds {split!r}; expected some of {ENV_SPLITS}")
        n = int(plain(cfg, f"scale.houses.{split}"))
        seeds += list(split_seeds(world_seed, split))[:n]
    if not seeds:
        raise ValueError("model.env_splits selects no houses")
    return seeds


def stage_env_kwargs(cfg: DictConfig) -> list[Mapping[str, Any]]:
    """`ObjectNavEnv` arguments per env process from the run config (houses dealt round-robin)."""
    m, sim = plain(cfg, "model"), SimConfig.of(cfg.sim)
    n_envs = int(m["n_envs"])
    base = {
        "img_size": int(cfg.scale.image_size),
        "max_steps": int(m["max_steps"]),
        "reward": str(m["reward"]),
        "success_reward": float(m["success_reward"]),
        "slack": float(m["slack"]),
        "allow_stop": bool(m["allow_stop"]),
        "renderer": sim.renderer,
        "grid_resolution": sim.grid_resolution,
        **sim.house_options(),
    }
    return [{**base, "house_seeds": hs} for hs in split_houses(stage_house_seeds(cfg), n_envs)]


def train_ppo_stage(cfg: DictConfig, out: Path, loggers: list, bc_ckpt: Path | None) -> Path:
    """The pipeline's learner stage for `model=ppo`: returns the saved model (out/ppo.zip).

    `model.init: bc` (the BC+RL rows) needs `bc_ckpt`, the BC learner's checkpoint (file or directory).
    """
    init = plain(cfg, "model.init")
    if init not in (None, "none", "bc"):
        raise ValueError(f"model.init must be null or 'bc', got {init!r}")
    if init == "bc" and bc_ckpt is None:
        raise ValueError("model.init=bc (BC+RL) needs the BC checkpoint (bc_ckpt is None)")
    if init != "bc" and bc_ckpt is not None:
        log.warning("model.init is %r: ignoring bc_ckpt %s", init, bc_ckpt)
        bc_ckpt = None
    m = plain(cfg, "model")
    return train_ppo(
        m,
        stage_env_kwargs(cfg),
        Path(out),
        int(m["frames"]),
        loggers,
        bc_ckpt,
        int(m["n_envs"]),
        int(cfg.seed),
    )
