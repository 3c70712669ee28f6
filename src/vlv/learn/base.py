"""What every value learner shares: the Q/V network and its target copy, Adam, target syncing,
the value-function API (`values`, `all_values`) and a tag in the checkpoint naming the learner.

Subclasses (`DQNLearner`, `TD0Learner`, `MCLearner`, `StrongLearner`, `StrongVLVLearner`) only
write `training_step`. The network outputs (B, n_actions, 5); `n_actions=1` is a state-value net. The
class sets the default (the 3 moves); `n_actions=K` gives K heads, one per latent action of labels from
`vlv.labels.latent`, and the value f(I, c) is then the max over the K latents.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING, Any

import lightning.pytorch as pl
import torch
from torch.nn import functional as F

from vlv.learn.nets import QNet
from vlv.sim.classes import NUM_CLASSES, NUM_MOVE_ACTIONS

if TYPE_CHECKING:
    from lightning.fabric.utilities.data import AttributeDict

LOSSES = ("mse", "huber")
# finetune: the whole network learns (the paper); frozen: the (pretrained) trunk is fixed and the learner
# stage trains the head on its features, computed once per frame (vlv.learn.features)
TRUNK_MODES = ("finetune", "frozen")


def regression_loss(pred: torch.Tensor, target: torch.Tensor, kind: str) -> torch.Tensor:
    """Mean squared error (the paper) or Huber loss over every element."""
    if kind == "mse":
        return F.mse_loss(pred, target)
    if kind == "huber":
        return F.smooth_l1_loss(pred, target)
    raise ValueError(f"unknown loss {kind!r}; expected one of {LOSSES}")


class ValueLearner(pl.LightningModule):
    """Base of the value learners. `learner_name` is written into checkpoints (`load_value_function`).

    The keyword defaults are for use from Python (tests, notebooks); a run builds the learner from its
    `model` config with every key given (`vlv.learn.fit.build_learner`, conf/model/*.yaml), so the values
    a run uses live there only (e.g. `channels_last: true` in dqn.yaml against False here).
    """

    if TYPE_CHECKING:  # save_hyperparameters() fills an AttributeDict (Lightning types any mapping)
        @property
        def hparams(self) -> AttributeDict: ...

    learner_name = "base"
    train_data = ""  # what vlv.learn.learner_stage loads for it: each learner class names its own
    n_actions = NUM_MOVE_ACTIONS
    uses_target = True

    def __init__(
        self,
        arch: str = "small",
        width: int = 16,
        image_size: int = 64,
        views: int = 1,
        lr: float = 1e-4,
        betas: tuple[float, float] = (0.9, 0.999),
        gamma: float = 0.99,
        target_sync: int = 1000,
        tau: float = 0.0,
        loss: str = "mse",
        channels_last: bool = False,
        pretrained_path: str | None = None,
        fusion: str = "early",
        compile: bool = False,
        trunk: str = "finetune",
        n_actions: int | None = None,
        **extra: Any,
    ) -> None:
        super().__init__()
        if loss not in LOSSES:
            raise ValueError(f"model.loss={loss!r} is invalid: expected one of {LOSSES}")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"model.gamma={gamma} is invalid: expected a discount in [0, 1]")
        if not 0.0 <= tau <= 1.0:
            raise ValueError(f"model.tau={tau} is invalid: expected 0 (hard sync) or a Polyak rate in (0, 1]")
        if int(target_sync) < 1:
            raise ValueError(f"model.target_sync={target_sync} is invalid: expected steps >= 1")
        if trunk not in TRUNK_MODES:
            raise ValueError(f"model.trunk={trunk!r} is invalid: expected one of {TRUNK_MODES}")
        if n_actions is not None:  # a Q-learner over K latent actions (vlv.labels.latent): K heads
            if int(n_actions) < 1 or (type(self).n_actions == 1 and int(n_actions) != 1):
                raise ValueError(f"n_actions={n_actions} is invalid for {type(self).__name__}: expected "
                                 f"{'1 (a state-value net)' if type(self).n_actions == 1 else '>= 1'}")
            self.n_actions = int(n_actions)
        self.save_hyperparameters()
        self.net = QNet(arch, width, image_size, views, self.n_actions, NUM_CLASSES, pretrained_path,
                        fusion=fusion, freeze_trunk=trunk == "frozen")
        self.target_net = copy.deepcopy(self.net) if self.uses_target else None
        if self.target_net is not None:
            self.target_net.requires_grad_(False)
        if channels_last:
            self.to(memory_format=torch.channels_last)

    def setup(self, stage: str) -> None:
        """`compile=True`: torch.compile the online and target nets for training (compiled in place, so
        state-dict keys and checkpoints are unchanged). Only for fitting: a value function loaded for
        evaluation runs eager, with no compile time in each evaluation worker."""
        if stage == "fit" and self.hparams.get("compile", False) and not getattr(self, "_compiled", False):
            self.net.compile()
            if self.target_net is not None:
                self.target_net.compile()
            self._compiled = True

    # ---- the value-function API -------------------------------------------------------------------
    @property
    def views(self) -> int:
        return int(self.hparams.views)

    @property
    def image_size(self) -> int:
        return int(self.hparams.image_size)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 (B, 3V, H, W) -> (B, n_actions, 5)."""
        return self.net(images)

    @torch.no_grad()
    def all_values(self, images: torch.Tensor) -> torch.Tensor:
        """f(I, c) = max_a Q(I, a, c) for every class: uint8 (B, 3V, H, W) -> float (B, 5), eval mode."""
        was_training = self.training
        self.eval()
        v = self.net(images).amax(dim=1)
        self.train(was_training)
        return v.float()

    @torch.no_grad()
    def values(self, images: torch.Tensor, classes: torch.Tensor) -> torch.Tensor:
        """f(I, c) for one class per image: (B, 3V, H, W) uint8, (B,) long -> (B,)."""
        classes = torch.as_tensor(classes, dtype=torch.long)
        if classes.ndim != 1 or classes.shape[0] != images.shape[0]:
            raise ValueError(f"classes must be (B,) with B={images.shape[0]}, got {tuple(classes.shape)}")
        if classes.numel() and (int(classes.min()) < 0 or int(classes.max()) >= NUM_CLASSES):
            raise ValueError(f"class indices must be in [0, {NUM_CLASSES}), got {classes.tolist()}")
        v = self.all_values(images)
        return v.gather(1, classes.to(v.device).view(-1, 1)).squeeze(1)

    # ---- training plumbing --------------------------------------------------------------------------
    def configure_optimizers(self) -> torch.optim.Optimizer:
        trainable = [p for p in self.net.parameters() if p.requires_grad]  # a frozen trunk's are not
        return torch.optim.Adam(trainable, lr=float(self.hparams.lr),
                                betas=tuple(self.hparams.betas))

    @torch.no_grad()
    def sync_target(self) -> None:
        """Polyak-average (tau > 0) or hard-copy (every `target_sync` steps) the online net into the target
        (its BatchNorm statistics are always copied)."""
        if self.target_net is None:
            return
        tau = float(self.hparams.tau)
        if tau > 0:
            for p_t, p in zip(self.target_net.parameters(), self.net.parameters(), strict=True):
                p_t.lerp_(p, tau)
            for b_t, b in zip(self.target_net.buffers(), self.net.buffers(), strict=True):
                b_t.copy_(b)
        elif self.global_step % int(self.hparams.target_sync) == 0:
            self.target_net.load_state_dict(self.net.state_dict())

    def on_train_batch_end(self, outputs: Any, batch: Any, batch_idx: int) -> None:
        self.sync_target()

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["vlv_learner"] = self.learner_name

    def log_q(self, prefix: str, q: torch.Tensor, batch_size: int) -> None:
        """Mean and max of predicted values (a sign of divergence when they leave [0, 1])."""
        self.log(f"{prefix}/q_mean", q.mean(), batch_size=batch_size)
        self.log(f"{prefix}/q_max", q.max(), batch_size=batch_size)


def taken(q: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """Q(I, a_t, c) for every class: q (B, A, C), action (B,) -> (B, C)."""
    b, _, c = q.shape
    return q.gather(1, action.long().view(b, 1, 1).expand(b, 1, c)).squeeze(1)
