"""Double DQN on pseudo-labelled quadruples (I_t, a_t, I_t+1, r_t+1) (paper: "Value Learning via
Off-policy Q-Learning" and Implementation Details "Q-Learning").

Every quadruple is a transition of the MDP of each of the 5 classes at once (the reward vector holds
r^c(I_t+1) for every class), so one update regresses all 5 Q(I_t, a_t, c) together. The target
(van Hasselt et al. 2016) picks the next action with the online net and values it with the target net,
and is clipped to [0, 1] as the paper does (rewards are 0/1, so values lie in [0, 1]):

    y_c = clip(r_c + gamma * Q_target(I', argmax_a' Q_online(I', a', c), c), 0, 1)

There is no terminal flag: a reward frame's target is already >= 1 and clips to 1, so Q* = gamma^k
where k is the number of steps from I' to the nearest reward frame.

`return_bound=True` adds the video's own discounted return G_t (`mc_returns`, the batch's `return`) as a
lower bound on the target, y_c = max(y_c, G_t,c) (optimality tightening, He et al. 2017). The tour's
continuation after a_t is one way to go on from I', so G_t <= Q*(I_t, a_t) and the fixed point stays
Q*; what changes is speed: a reward k frames ahead reaches I_t at once instead of after k target syncs.

`n_step=n > 1` unrolls the target along the video n frames (Sutton 1988; Rainbow, Hessel et al. 2018):
y_c = clip(partial_c + discount_c * Q_target(I_t+n, argmax_a' Q_online(I_t+n, a', c), c), 0, 1), where
`nstep_parts` gives partial = gamma^(k-1), discount = 0 when the first reward frame is k <= n steps on,
and partial = 0, discount = gamma^n otherwise. A reward travels n frames per target sync instead of one;
the price is the tour's own actions inside the window (off-policy bias, none for n = 1).
"""

from __future__ import annotations

from collections.abc import Mapping

import torch

from vlv.learn.base import ValueLearner, regression_loss, taken


def double_dqn_target(
    q_next_online: torch.Tensor, q_next_target: torch.Tensor, reward: torch.Tensor,
    gamma: float | torch.Tensor,
) -> torch.Tensor:
    """y = clip(r + gamma * Q_target(I', argmax_a' Q_online(I', a')), 0, 1), per class.

    q_next_online, q_next_target: (B, A, C); reward: (B, C); gamma: a float or (B, C) (n-step
    discounts) -> y: (B, C).
    """
    a_star = q_next_online.argmax(dim=1, keepdim=True)          # (B, 1, C): online net chooses
    q_next = q_next_target.gather(1, a_star).squeeze(1)          # (B, C):    target net evaluates
    return (reward + gamma * q_next).clamp(0.0, 1.0)


def vanilla_dqn_target(
    q_next_target: torch.Tensor, reward: torch.Tensor, gamma: float | torch.Tensor
) -> torch.Tensor:
    """y = clip(r + gamma * max_a' Q_target(I', a'), 0, 1), per class (DQN, Mnih et al. 2015)."""
    return (reward + gamma * q_next_target.amax(dim=1)).clamp(0.0, 1.0)


class DQNLearner(ValueLearner):
    """Q(I, a, c) by (Double) DQN. `double=False` uses the vanilla max target (for comparison).

    `n_actions=K` learns Q over K latent actions (labels of `vlv.labels.latent`, LAQ): the same update
    with A = K, and f(I, c) = max over the K latents."""

    learner_name = "dqn"
    train_data = "q_learning"  # quadruples, with n-step parts and the return bound when configured

    def __init__(self, double: bool = True, return_bound: bool = False, n_step: int = 1, **kwargs) -> None:
        if int(n_step) < 1:
            raise ValueError(f"model.n_step must be >= 1, got {n_step}")
        super().__init__(double=double, return_bound=return_bound, n_step=int(n_step), **kwargs)

    def q_loss(self, batch: Mapping[str, torch.Tensor], prefix: str = "train") -> torch.Tensor:
        """The TD loss of one batch of quadruples (also used by `StrongVLVLearner`)."""
        obs, action = batch["obs"], batch["action"]
        q = self.net(obs)                                           # (B, A, C)
        q_taken = taken(q, action)                                  # (B, C)
        assert self.target_net is not None  # uses_target
        with torch.no_grad():
            if self.hparams.n_step > 1:                             # bootstrap n frames on
                for key in ("nstep_obs", "nstep_reward", "nstep_discount"):
                    if key not in batch:
                        raise ValueError(f"model.n_step > 1 needs batch key {key!r} (wrap the dataset "
                                         "with with_nstep)")
                next_obs = batch["nstep_obs"]
                reward = batch["nstep_reward"].float().to(self.device)              # (B, C)
                gamma: torch.Tensor | float = batch["nstep_discount"].float().to(self.device)  # (B, C)
            else:
                next_obs = batch["next_obs"]
                reward = batch["reward"].float().to(self.device)                    # (B, C)
                gamma = float(self.hparams.gamma)
            q_next_target = self.target_net(next_obs)               # (B, A, C)
            if self.hparams.double:
                q_next_online = self.net(next_obs)                  # (B, A, C)
                y = double_dqn_target(q_next_online, q_next_target, reward, gamma)
            else:
                y = vanilla_dqn_target(q_next_target, reward, gamma)
            if self.hparams.return_bound:
                if "return" not in batch:
                    raise ValueError("model.return_bound needs batch key 'return' (wrap the dataset "
                                     "with with_returns)")
                y = torch.maximum(y, batch["return"].float().to(self.device))   # (B, C)
        loss = regression_loss(q_taken, y, self.hparams.loss)
        b = obs.shape[0]
        self.log(f"{prefix}/loss", loss, prog_bar=True, batch_size=b)
        self.log(f"{prefix}/td_error", (q_taken - y).abs().mean(), batch_size=b)
        self.log_q(prefix, q.detach(), b)
        return loss

    def training_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self.q_loss(batch)
