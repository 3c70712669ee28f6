"""Behaviour cloning on pseudo-labelled videos, BCO(0) (paper: "Behavior Cloning (BC) on
Pseudo-Labeled Videos"; Torabi et al. 2018).

1. `bc_segments`: in each video, every frame where the detector starts firing for class c
   (reward r^c goes 0 -> 1) ends a segment; the `horizon` frames before it, labelled with their
   pseudo actions (the action from frame t to t+1), are a demonstration of reaching c.
   With `with_stop` the reward frame itself is appended with the label STOP.
2. `BCNet`: a CNN (the small ResNet trunk, pooled) per frame, concatenated with the class one-hot,
   then a recurrent core (`rnn`: a GRU, the paper's CNN+GRU, or an LSTM, the cell of RecurrentPPO, so
   that BC + RL can start from the whole policy), then logits over 3 move actions (+ STOP);
   cross-entropy on the labelled steps.
3. `BCPolicy`: the agent the evaluation loop runs: `reset(episode)`, `act(obs) -> action`, carrying
   the recurrent state from step to step.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import lightning.pytorch as pl
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from torch.utils.data import Dataset

from vlv.checkpoints import load_checkpoint
from vlv.learn.datamodule import _chw
from vlv.learn.nets import make_trunk, to_float
from vlv.sim.classes import NUM_CLASSES, NUM_MOVE_ACTIONS, STOP
from vlv.sim.episodes import episode_seed

if TYPE_CHECKING:
    from lightning.fabric.utilities.data import AttributeDict

IGNORE = -100  # label of padded steps (cross-entropy ignore_index)


def bc_segments(rewards: np.ndarray, horizon: int) -> list[tuple[int, int, int]]:
    """(start, end, c) for every onset of reward for class c at frame `end` >= 1 of one video.

    The segment's frames are start..end-1 (at most `horizon` of them), whose actions lead to `end`.
    """
    r = np.asarray(rewards) > 0.5
    if r.ndim != 2:
        raise ValueError(f"rewards must be (T, C), got shape {r.shape}")
    if horizon < 1:
        raise ValueError(f"bc horizon must be >= 1, got {horizon}")
    out = []
    for c in range(r.shape[1]):
        for t in range(1, r.shape[0]):
            if r[t, c] and not r[t - 1, c]:
                out.append((max(0, t - horizon), t, c))
    return out


class BCSequences(Dataset):
    """Demonstration segments of a list of videos, padded to `horizon` (+1 with stop) steps.

    Items: `frames` uint8 (L, 3, H, W), `actions` int64 (L,) (IGNORE where padded), `goal` int64.
    """

    def __init__(
        self, frames: Sequence[Any], actions: Sequence[Any], rewards: Sequence[Any], horizon: int = 20,
        with_stop: bool = True,
    ) -> None:
        if not (len(frames) == len(actions) == len(rewards)):
            raise ValueError("frames, actions and rewards must list the same videos")
        self.frames = [_chw(f) for f in frames]
        self.actions = [torch.as_tensor(np.asarray(a), dtype=torch.long) for a in actions]
        self.horizon, self.with_stop = int(horizon), bool(with_stop)
        self.length = self.horizon + int(self.with_stop)
        self.items = [(i, *seg) for i, r in enumerate(rewards) for seg in bc_segments(np.asarray(r), horizon)]

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, j: int) -> dict[str, torch.Tensor]:
        i, start, end, c = self.items[j]
        stop = end + 1 if self.with_stop else end
        x = self.frames[i][start:stop]                               # (n, 3, H, W)
        y = self.actions[i][start:end]
        if self.with_stop:
            y = torch.cat([y, torch.tensor([STOP])])
        n = len(x)
        frames = torch.zeros((self.length, *x.shape[1:]), dtype=torch.uint8)
        frames[:n] = x
        labels = torch.full((self.length,), IGNORE, dtype=torch.long)
        labels[:n] = y
        return {"frames": frames, "actions": labels, "goal": torch.tensor(c)}


RNNS = ("gru", "lstm")


class BCNet(nn.Module):
    """(B, L, 3, H, W) uint8 frames + (B,) goal class -> logits (B, L, n_out), recurrent state."""

    def __init__(self, arch: str = "small", width: int = 16, hidden: int = 128, n_out: int = 4,
                 pretrained_path: str | None = None, rnn: str = "gru") -> None:
        super().__init__()
        if rnn not in RNNS:
            raise ValueError(f"model.rnn must be one of {RNNS}, got {rnn!r}")
        self.trunk = make_trunk(arch, width, pretrained_path)
        self.pool = nn.AdaptiveAvgPool2d(1)
        feat = self.trunk.out_channels + NUM_CLASSES
        self.embed = nn.Sequential(nn.Linear(feat, hidden), nn.ReLU(inplace=True))
        self.core = (nn.GRU if rnn == "gru" else nn.LSTM)(hidden, hidden, batch_first=True)
        self.out = nn.Linear(hidden, n_out)

    def forward(
        self, frames: torch.Tensor, goal: torch.Tensor, h: Any = None
    ) -> tuple[torch.Tensor, Any]:
        b, l = frames.shape[:2]
        x = to_float(frames.reshape(b * l, *frames.shape[2:]), self.out.weight.device)
        f = self.pool(self.trunk(x)).flatten(1).view(b, l, -1)                 # (B, L, F)
        onehot = F.one_hot(goal.long().to(f.device), NUM_CLASSES).float()      # (B, 5)
        z = self.embed(torch.cat([f, onehot[:, None].expand(b, l, NUM_CLASSES)], dim=2))
        y, h = self.core(z, h)                                                 # (B, L, hidden)
        return self.out(y), h


class BCLearner(pl.LightningModule):
    """Cross-entropy behaviour cloning of the pseudo-labelled actions on demonstration segments."""

    if TYPE_CHECKING:  # save_hyperparameters() fills an AttributeDict (Lightning types any mapping)
        @property
        def hparams(self) -> AttributeDict: ...

    learner_name = "bc"
    train_data = "demonstrations"  # pseudo-labelled segments that end at a detection (BCSequences)

    def __init__(self, arch: str = "small", width: int = 16, hidden: int = 128, with_stop: bool = True,
                 lr: float = 1e-3, image_size: int = 64, bc_horizon: int = 20,
                 pretrained_path: str | None = None, rnn: str = "gru", views: int = 1) -> None:
        super().__init__()
        if int(views) != 1:
            raise ValueError(f"model.views={views}: behaviour cloning sees the front view only (views=1)")
        self.save_hyperparameters(ignore=["views"])
        self.net = BCNet(arch, width, hidden, NUM_MOVE_ACTIONS + int(with_stop), pretrained_path, rnn)

    def training_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        logits, _ = self.net(batch["frames"], batch["goal"])                   # (B, L, A)
        labels = batch["actions"]                                              # (B, L)
        loss = F.cross_entropy(logits.flatten(0, 1), labels.flatten(), ignore_index=IGNORE)
        mask = labels != IGNORE
        acc = (logits.argmax(-1) == labels)[mask].float().mean()
        self.log("train/loss", loss, prog_bar=True, batch_size=labels.shape[0])
        self.log("train/acc", acc, prog_bar=True, batch_size=labels.shape[0])
        return loss

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=float(self.hparams.lr))

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["vlv_learner"] = self.learner_name


class BCPolicy:
    """The BC agent: `reset(episode)`, then `act(obs)` per step with obs = {rgb (S,S,3) uint8, goal int}.

    Actions are greedy (argmax) unless `sample=True`. Returns FORWARD/LEFT/RIGHT, or STOP when the
    net was trained with a stop label and predicts it, unless `moves_only`: then the STOP logit is
    masked and the policy's best movement is taken. Evaluation uses `moves_only`, as the method's own
    stop is never used there (the oracle or the detector criterion stops), and a STOP that ends
    nothing would leave a greedy policy looking at the same frame, predicting STOP again.
    """

    def __init__(
        self, learner: BCLearner, sample: bool = False, seed: int = 0, moves_only: bool = False
    ) -> None:
        self.learner = learner.eval()
        self.sample = sample
        self.moves_only = moves_only
        self.seed = int(seed)
        self.rng = torch.Generator().manual_seed(self.seed)
        self.h: Any = None
        self.goal: int | None = None

    def reset(self, episode: Any = None, world: Any = None) -> None:
        """Start an episode: clear the recurrent state; take the goal class from the episode if it has one."""
        self.h = None
        goal = None
        if isinstance(episode, Mapping):
            goal = episode.get("goal", episode.get("target"))
        elif episode is not None:   # vlv.sim.episodes.Episode: `target` is the class index
            goal = getattr(episode, "target", getattr(episode, "goal", None))
        self.goal = int(goal) if isinstance(goal, int | np.integer) else None
        if episode is not None and not isinstance(episode, Mapping):  # sampling reproducible per episode
            self.rng.manual_seed(episode_seed(episode, self.seed))

    @torch.no_grad()
    def act(self, obs: Mapping[str, Any]) -> int:
        if "rgb" not in obs:
            raise ValueError("BCPolicy.act needs obs['rgb'] (S, S, 3) uint8")
        goal = obs.get("goal", self.goal)
        if goal is None:
            raise ValueError("BCPolicy.act needs obs['goal'] (class index) or an episode with a goal")
        rgb = np.asarray(obs["rgb"])
        size = int(self.learner.hparams.image_size)
        if rgb.shape[:2] != (size, size):
            rgb = cv2.resize(rgb, (size, size), interpolation=cv2.INTER_AREA)
        x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None, None]  # (1, 1, 3, S, S)
        logits, self.h = self.learner.net(x, torch.tensor([int(goal)]), self.h)
        logits = logits[0, -1]                                                  # (A,)
        if self.moves_only:
            logits = logits[:NUM_MOVE_ACTIONS]
        if self.sample:
            return int(torch.multinomial(logits.softmax(-1), 1, generator=self.rng))
        return int(logits.argmax())


def load_bc_policy(
    path: str | Path, sample: bool = False, moves_only: bool = False, seed: int = 0
) -> BCPolicy:
    """A BCPolicy from a checkpoint written by `fit_learner` for a BCLearner (`bc.ckpt`)."""
    path = Path(path)
    if path.is_dir():
        path = path / "bc.ckpt"
    ckpt = load_checkpoint(path, "behaviour cloning checkpoint")
    if not isinstance(ckpt, dict) or ckpt.get("vlv_learner") != "bc":
        raise ValueError(f"{path} is not a behaviour cloning checkpoint")
    hp = dict(ckpt["hyper_parameters"])
    hp["pretrained_path"] = None
    learner = BCLearner(**hp)
    learner.load_state_dict(ckpt["state_dict"])
    return BCPolicy(learner, sample=sample, seed=seed, moves_only=moves_only)
