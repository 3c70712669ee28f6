"""Strong supervision (paper: "Strong Supervision Value Function"): regress ground-truth Q values
computed from the labelled maps of the V_syn houses, alone (`strong`) or jointly with Q-learning on
pseudo-labelled video quadruples (`strong_vlv`).

Ground truth: the frame store gives `steps_next` (T, 3, 5), the number of robot actions (forward steps
beyond the success radius plus the 30-degree turns to face the shortest path; `vlv.sim.optimal`) from
the pose after each move action to success for each class. The true Q value is gamma^steps_next: the
optimal return under the robot's own actions, turns included, and the clipped Q-learning fixed point
(Q = 1 once the agent is within success distance). Unreachable (inf) goals give 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import torch

from vlv.learn.base import regression_loss
from vlv.learn.dqn import DQNLearner


def strong_q_targets(steps_next: torch.Tensor, gamma: float) -> torch.Tensor:
    """gamma ** steps elementwise; inf/nan steps (unreachable) -> 0.

    steps_next: (B, 3, 5) actions to success -> (B, 3, 5) in [0, 1].
    """
    n = steps_next.float()
    q = torch.pow(torch.tensor(float(gamma), device=n.device), n)
    return torch.where(torch.isfinite(n), q, torch.zeros_like(q))


def expected_strong_value(steps: float, gamma: float) -> float:
    """Scalar form of `strong_q_targets` (documentation and tests)."""
    return gamma ** steps if math.isfinite(steps) else 0.0


class StrongLearner(DQNLearner):
    """Q(I, a, c) regressed on `strong_q_targets(batch["steps_next"])` for all 3 actions and 5 classes."""

    learner_name = "strong"
    train_data = "strong"  # frames with gamma^steps from the labelled maps (StoreStrongDataset)
    uses_target = False

    # self: any DQNLearner, as StrongVLVLearner borrows this method
    def strong_loss(self: DQNLearner, batch: Mapping[str, torch.Tensor],
                    prefix: str = "train") -> torch.Tensor:
        if "steps_next" not in batch:
            raise ValueError("the strong learner needs batch key 'steps_next' (B, 3, 5) "
                             "(the frame store meta; see StoreStrongDataset)")
        q = self.net(batch["obs"])                                          # (B, 3, 5)
        y = strong_q_targets(batch["steps_next"].to(self.device), float(self.hparams.gamma))  # (B, 3, 5)
        loss = regression_loss(q, y, self.hparams.loss)
        b = q.shape[0]
        self.log(f"{prefix}/strong_loss", loss, prog_bar=True, batch_size=b)
        self.log_q(prefix, q.detach(), b)
        return loss

    def training_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self.strong_loss(batch)


class StrongVLVLearner(DQNLearner):
    """Strong supervision plus Double-DQN on a second quadruple stream, trained jointly.

    The batch is a dict `{"strong": strong-batch, "vlv": quadruple-batch}` (a Lightning
    `CombinedLoader`, see `joint_loader`); loss = strong_loss + vlv_weight * q_loss.
    """

    learner_name = "strong_vlv"
    train_data = "strong+q_learning"  # both streams, one batch of each per step (joint_loader)

    def __init__(self, vlv_weight: float = 1.0, **kwargs: Any) -> None:
        super().__init__(vlv_weight=vlv_weight, **kwargs)

    strong_loss = StrongLearner.strong_loss

    def training_step(self, batch: Mapping[str, Any], batch_idx: int) -> torch.Tensor:
        if not isinstance(batch, Mapping) or set(batch) != {"strong", "vlv"}:
            raise ValueError("strong_vlv needs batches {'strong': ..., 'vlv': ...} (use joint_loader)")
        loss = self.strong_loss(batch["strong"]) + float(self.hparams.vlv_weight) * self.q_loss(batch["vlv"],
                                                                                             "train_vlv")
        self.log("train/loss", loss, prog_bar=True, batch_size=batch["strong"]["obs"].shape[0])
        return loss


def joint_loader(strong_loader: Any, vlv_loader: Any) -> Any:
    """Both streams in one loader; each step draws one batch of each (the longer one sets the length)."""
    from lightning.pytorch.utilities import CombinedLoader

    return CombinedLoader({"strong": strong_loader, "vlv": vlv_loader}, mode="max_size_cycle")
