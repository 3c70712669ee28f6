"""The trained value function f(I, c) as the navigation policy sees it, loaded from a checkpoint.

    vf = load_value_function("run/learner/value.ckpt", device="cpu")
    vf.values(images_uint8_B3HW, classes_long_B)   # (B,) = max_a Q(I, a, c)
    vf.all_values(images_uint8_B3HW)               # (B, 5)
    vf.views, vf.image_size                        # 1 or 4 (then images are (B, 12, H, W)); pixels

Images may also be numpy arrays (B, H, W, 3) (or (B, V, H, W, 3) for 4 views); they are converted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from vlv.checkpoints import load_checkpoint
from vlv.learn.base import ValueLearner
from vlv.learn.datamodule import _chw
from vlv.learn.dqn import DQNLearner
from vlv.learn.policy_eval import MCLearner, TD0Learner
from vlv.learn.strong import StrongLearner, StrongVLVLearner

# The value learners by the `vlv_learner` name their checkpoints record.
LEARNERS: dict[str, type[ValueLearner]] = {
    c.learner_name: c for c in (DQNLearner, TD0Learner, MCLearner, StrongLearner, StrongVLVLearner)
}


class ValueFunction:
    """A thin, eval-mode wrapper of a value learner (any of dqn, td0, mc, strong, strong_vlv)."""

    def __init__(self, learner: ValueLearner, batch_size: int = 256) -> None:
        self.learner = learner.eval()
        self.batch_size = int(batch_size)

    @property
    def name(self) -> str:
        return self.learner.learner_name

    @property
    def views(self) -> int:
        return self.learner.views

    @property
    def image_size(self) -> int:
        return self.learner.image_size

    @property
    def device(self) -> torch.device:
        return self.learner.device

    def to(self, device: str | torch.device) -> ValueFunction:
        self.learner.to(device)
        return self

    def _images(self, images: Any) -> torch.Tensor:
        if isinstance(images, np.ndarray):
            images = _chw(images)
        if not torch.is_tensor(images) or images.dtype != torch.uint8:
            raise ValueError("images must be a uint8 tensor (B, 3*views, H, W) or numpy (B, H, W, 3)")
        return images

    @torch.no_grad()
    def all_values(self, images: Any) -> torch.Tensor:
        """f(I, c) for the 5 classes: (B, 3V, H, W) uint8 -> float32 (B, 5) on the CPU."""
        x = self._images(images)
        bs = self.batch_size
        out = [self.learner.all_values(x[i : i + bs]).cpu() for i in range(0, len(x), bs)]
        return torch.cat(out) if out else torch.zeros(0, 5)

    @torch.no_grad()
    def values(self, images: Any, classes: Any) -> torch.Tensor:
        """f(I, c_i) per image: (B, 3V, H, W) uint8, (B,) long -> float32 (B,) on the CPU."""
        x = self._images(images)
        classes = torch.as_tensor(np.asarray(classes), dtype=torch.long).view(-1)
        if len(classes) != len(x):
            raise ValueError(f"got {len(x)} images but {len(classes)} classes")
        if classes.numel() and (int(classes.min()) < 0 or int(classes.max()) >= 5):
            raise ValueError(f"class indices must be in [0, 5), got {classes.unique().tolist()}")
        v = self.all_values(x)
        return v.gather(1, classes.view(-1, 1)).squeeze(1)

    @torch.no_grad()
    def q_values(self, images: Any) -> torch.Tensor:
        """The raw network output (B, n_actions, 5): Q for dqn/strong, V (n_actions=1) for td0/mc."""
        self.learner.eval()
        return self.learner.net(self._images(images)).float().cpu()


def load_value_function(path: str | Path, device: str | torch.device = "cpu") -> ValueFunction:
    """Load a value learner's checkpoint (`value.ckpt`, `last.ckpt`, or a folder holding `value.ckpt`)."""
    path = Path(path)
    if path.is_dir():
        path = path / "value.ckpt"
    ckpt = load_checkpoint(path, "value function checkpoint")
    name = ckpt.get("vlv_learner") if isinstance(ckpt, dict) else None
    if name not in LEARNERS:
        raise ValueError(f"{path} is not a value-learner checkpoint (vlv_learner={name!r}; "
                         f"expected one of {tuple(LEARNERS)})")
    hp = dict(ckpt.get("hyper_parameters", {}))
    hp["pretrained_path"] = None  # the weights come from the checkpoint
    learner = LEARNERS[name](**hp)
    learner.load_state_dict(ckpt["state_dict"])
    return ValueFunction(learner.to(device))
