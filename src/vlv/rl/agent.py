"""The trained PPO policy as an evaluation agent: `reset(episode, world)` and `act(obs) -> action`.

`PPOAgent` carries the LSTM state from step to step (cleared at reset) and samples its action from the
policy's distribution with a generator seeded from the episode's content (Habitat's evaluation samples
too; `deterministic=True` takes the argmax), so serial and parallel evaluation agree. Observations of
the evaluation loop (rgb (S,S,3) uint8, depth (S,S) metres, goal) are converted to the training env's
(depth clipped to 10 m with a channel axis; images resized when the sizes differ).

`PPOAgentFactory` is what each evaluation worker calls: the policy alone (Oracle Stop), or wrapped in
`vlv.nav.agents.StepStopAgent`, the paper's stopping criterion checked at every step (Policy Stop).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

from vlv.checkpoints import UnsafeCheckpointError
from vlv.fileio import file_sha256
from vlv.nav.agents import StepStopAgent
from vlv.nav.factory import load_detector_spec
from vlv.nav.stopping import StopCriterion
from vlv.rl.policy import policy_kwargs
from vlv.rl.ppo import META_FILE, MODEL_FILE
from vlv.sim.env import MAX_DEPTH
from vlv.sim.episodes import episode_seed


def resolve_model_path(path: str | Path) -> Path:
    """out/ppo.zip from the file or its stage directory."""
    path = Path(path)
    if path.is_dir():
        path = path / MODEL_FILE
    if not path.is_file():
        raise FileNotFoundError(f"PPO model not found: {path}")
    return path


def load_ppo(path: str | Path, device: str = "cpu") -> Any:
    """The saved RecurrentPPO (no environment attached), only as `train_ppo_stage` wrote it.

    sb3's zip unpickles its spaces and schedules with cloudpickle, so a file from elsewhere could run
    code on load. It is read only when its sha256 is the one `train_ppo_stage` recorded in ppo.json
    beside it at save time; any other zip (or one changed since) is refused before it is opened."""
    from sb3_contrib import RecurrentPPO

    path = resolve_model_path(path)
    verify_model_file(path)
    return RecurrentPPO.load(path, device=device, custom_objects=_without_start_weights(path))


def _without_start_weights(path: Path) -> dict[str, Any] | None:
    """`custom_objects` that drop the RGB trunk's start weights (`model.pretrained_path`) from the saved
    policy settings: the zip holds the trained weights, and the stage is keyed by the start file's
    content, so it is reused after that file moved and must not need it."""
    model = json.loads((path.parent / META_FILE).read_text()).get("model") or {}
    if not model.get("pretrained_path"):
        return None
    kwargs = policy_kwargs(model)
    kwargs["features_extractor_kwargs"]["pretrained_path"] = None
    return {"policy_kwargs": kwargs}


def verify_model_file(path: Path) -> None:
    """Raise UnsafeCheckpointError unless ppo.json beside `path` records `path`'s sha256."""
    meta = path.parent / META_FILE
    recorded = json.loads(meta.read_text()).get("sha256") if meta.is_file() else None
    if not recorded:
        raise UnsafeCheckpointError(
            f"refusing to load PPO model {path}: no sha256 recorded for it in {meta} (only models saved by "
            "vlv's learner stage load, since loading a zip from elsewhere could run code)")
    actual = file_sha256(path)
    if actual != recorded:
        raise UnsafeCheckpointError(f"refusing to load PPO model {path}: its sha256 {actual[:16]}... is not "
                                    f"the {recorded[:16]}... recorded at save time in {meta}")


class PPOAgent:
    """A RecurrentPPO policy stepping through one episode at a time."""

    def __init__(self, model: Any, deterministic: bool = False, seed: int = 0) -> None:
        self.policy = model.policy
        self.policy.set_training_mode(False)
        space = self.policy.observation_space
        self.size = int(space["depth"].shape[0])
        self.n_actions = int(model.action_space.n)
        self.deterministic, self.seed = bool(deterministic), int(seed)
        self.rng = torch.Generator().manual_seed(self.seed)
        self.state: tuple[torch.Tensor, torch.Tensor] | None = None
        self.first = True

    def reset(self, episode: Any = None, world: Any = None) -> None:
        """Clear the recurrent state; seed the action sampling from the episode."""
        shape = self.policy.lstm_hidden_state_shape  # (layers, 1, hidden)
        zeros = torch.zeros(shape, dtype=torch.float32, device=self.policy.device)
        self.state = (zeros, zeros.clone())
        self.first = True
        if episode is not None:
            self.rng = torch.Generator().manual_seed(episode_seed(episode, self.seed))

    def _obs(self, obs: Mapping[str, Any]) -> dict[str, np.ndarray | np.int64]:
        for key in ("rgb", "depth", "goal"):
            if key not in obs:
                raise ValueError(f"PPOAgent.act needs obs[{key!r}]; got keys {sorted(obs)}")
        rgb: np.ndarray = np.asarray(obs["rgb"], dtype=np.uint8)
        depth: np.ndarray = np.asarray(obs["depth"], dtype=np.float32)
        depth = depth[..., 0] if depth.ndim == 3 else depth
        if rgb.shape[:2] != (self.size, self.size):
            rgb = cv2.resize(rgb, (self.size, self.size), interpolation=cv2.INTER_AREA)
            depth = cv2.resize(depth, (self.size, self.size), interpolation=cv2.INTER_NEAREST)
        depth = np.minimum(np.nan_to_num(depth, nan=MAX_DEPTH, posinf=MAX_DEPTH), MAX_DEPTH)[..., None]
        return {"rgb": rgb, "depth": depth.astype(np.float32), "goal": np.int64(int(obs["goal"]))}

    @torch.no_grad()
    def probs(self, obs: Mapping[str, Any]) -> torch.Tensor:
        """Action probabilities (n_actions,) for `obs`, advancing the recurrent state."""
        if self.state is None:
            self.reset()
        x, _ = self.policy.obs_to_tensor(self._obs(obs))
        starts = torch.tensor([float(self.first)], device=self.policy.device)
        dist, self.state = self.policy.get_distribution(x, self.state, starts)
        self.first = False
        return dist.distribution.probs[0].cpu()

    def act(self, obs: Mapping[str, Any]) -> int:
        p = self.probs(obs)
        if self.deterministic:
            return int(p.argmax())
        return int(torch.multinomial(p, 1, generator=self.rng))


@dataclass
class PPOAgentFactory:
    """Builds the evaluation agent from paths inside the calling process (picklable).

    `model`: ppo.zip or its directory; `detector`: a detector checkpoint path or "true" (segmentation),
    with `thresholds` (per-class d_c) for Policy Stop; without them the agent never stops by itself.
    """

    model: str
    detector: str | None = None
    thresholds: dict[str, float] | float | None = None
    tau: float = 0.75
    seed: int = 0
    deterministic: bool = False

    def __call__(self) -> Any:
        agent = PPOAgent(load_ppo(self.model), self.deterministic, self.seed)
        if self.thresholds is None or self.detector is None:
            return agent
        return StepStopAgent(
            agent, load_detector_spec(self.detector), StopCriterion(self.thresholds, self.tau)
        )


def model_meta(path: str | Path) -> dict[str, Any]:
    """ppo.json beside the model (frames trained, sensors, reward, ...)."""
    meta = resolve_model_path(path).parent / META_FILE
    if not meta.is_file():
        raise FileNotFoundError(f"PPO model metadata not found: {meta}")
    return json.loads(meta.read_text())
