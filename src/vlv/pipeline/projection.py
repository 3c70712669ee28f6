"""A projected duration for runs at the paper's sizes on a machine without a GPU.

`scale=paper` (224 px, the paper's ResNet-18 Q-network, 300K updates) is meant for a GPU. Started without
one, `vlv.train` times a few updates of the run's own Q-network on this CPU and warns with the hours its
learner stage alone would take, before anything is built.
"""

from __future__ import annotations

import time
from typing import Any, cast

import torch
from omegaconf import DictConfig, OmegaConf

from vlv.learn.nets import build_qnet

TIMED_UPDATES = 2


def learner_seconds_per_update(model: dict[str, Any], image_size: int, batch: int) -> float:
    """Wall seconds of one forward + backward + Adam step of the Q-network of `model` (timed over
    `TIMED_UPDATES` after one warm-up)."""
    net = build_qnet({**model, "pretrained_path": None}, image_size)
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    views = int(model["views"])
    images = torch.randint(0, 256, (batch, 3 * views, image_size, image_size), dtype=torch.uint8)

    def update() -> None:
        opt.zero_grad()
        net(images).square().mean().backward()
        opt.step()

    update()
    t0 = time.perf_counter()
    for _ in range(TIMED_UPDATES):
        update()
    return (time.perf_counter() - t0) / TIMED_UPDATES


# the learners whose network is the Q-network `build_qnet` makes (BC and PPO have their own)
QNET_LEARNERS = ("vlv.learn.dqn.", "vlv.learn.strong.", "vlv.learn.policy_eval.")
GENERIC = "scale=paper without a GPU: the paper's sizes are meant for a GPU (README, Scaling out)"


def paper_cpu_warning(cfg: DictConfig) -> str | None:
    """The warning for a `scale=paper` run on a machine without CUDA (None otherwise); for a Q-learner,
    with its learner stage's projected hours at the seconds per update measured now."""
    if OmegaConf.select(cfg, "scale.name") != "paper" or torch.cuda.is_available():
        return None
    model = cast(dict[str, Any], OmegaConf.to_container(cfg.model, resolve=True) if "model" in cfg else {})
    target = str(model.get("_target_") or "")
    if "learner" not in list(cfg.stages) or not target.startswith(QNET_LEARNERS):
        return GENERIC
    size, batch, steps = int(cfg.scale.image_size), int(model["batch_size"]), int(model["steps"])
    s = learner_seconds_per_update(model, size, batch)
    return (f"scale=paper without a GPU: the learner's {steps} updates (batch {batch}, {size} px) alone "
            f"project to {steps * s / 3600:.0f} h on this CPU ({s:.2f} s per update measured now); the "
            "paper's sizes are meant for a GPU (README, Scaling out). Stop now (Ctrl-C) unless you mean it.")
