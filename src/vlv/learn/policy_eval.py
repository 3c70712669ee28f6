"""Action-agnostic policy evaluation: TD(0) and Monte Carlo (paper: "Is action pseudo-labeling
necessary?"). Both learn V(I, c), the value of the policy that filmed the videos, not the optimal one.

Values use the same clipped backup as Q-learning, so their fixed points are comparable:
V(I_t) = clip(r_t+1 + gamma * V(I_t+1), 0, 1), i.e. gamma^(k-1) where k is the number of frames until
the video's next reward frame (0 if it never comes).

- `td0`: bootstraps from a target copy of V on consecutive frames: y = clip(r + gamma V_target(I'), 0, 1).
- `mc`: regresses the same quantity computed exactly along each video (`vlv.labels.rewards.mc_returns`);
  the batch carries it as `return` (B, 5) (see `vlv.learn.datamodule.with_returns`).
"""

from __future__ import annotations

from collections.abc import Mapping

import torch

from vlv.learn.base import ValueLearner, regression_loss


class TD0Learner(ValueLearner):
    """V(I, c) by TD(0) on consecutive frames; ignores the action labels."""

    learner_name = "td0"
    train_data = "quadruples"  # the videos' own next frames, no max over actions
    n_actions = 1

    def training_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        obs, next_obs = batch["obs"], batch["next_obs"]
        reward = batch["reward"].float().to(self.device)            # (B, C)
        v = self.net(obs)[:, 0]                                     # (B, C)
        assert self.target_net is not None  # uses_target
        with torch.no_grad():
            v_next = self.target_net(next_obs)[:, 0]                # (B, C)
            y = (reward + float(self.hparams.gamma) * v_next).clamp(0.0, 1.0)
        loss = regression_loss(v, y, self.hparams.loss)
        b = obs.shape[0]
        self.log("train/loss", loss, prog_bar=True, batch_size=b)
        self.log("train/td_error", (v - y).abs().mean(), batch_size=b)
        self.log_q("train", v.detach(), b)
        return loss


class MCLearner(ValueLearner):
    """V(I, c) regressed on Monte Carlo returns along each video (`batch["return"]`)."""

    learner_name = "mc"
    train_data = "returns"  # quadruples with each frame's discounted return along its video
    n_actions = 1
    uses_target = False

    def training_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        if "return" not in batch:
            raise ValueError("the mc learner needs batch key 'return' (wrap the dataset with with_returns)")
        obs = batch["obs"]
        g = batch["return"].float().to(self.device)                 # (B, C)
        v = self.net(obs)[:, 0]                                     # (B, C)
        loss = regression_loss(v, g, self.hparams.loss)
        b = obs.shape[0]
        self.log("train/loss", loss, prog_bar=True, batch_size=b)
        self.log_q("train", v.detach(), b)
        return loss
