"""Latent actions learned from videos alone: the "latent action mining" of LAQ (Chang, Gupta and Gupta,
"Learning Value Functions from Undirected State-only Experience", ICLR 2022), with no interaction data and
no inverse model.

A forward model predicts the next frame from the current one and one of K discrete codes z, and a
transition's latent action is the code that predicts it best:

    x_t    = the frame, ImageNet-normalised and average-pooled to s x s px   (B, 3, s*s)
    pred_z = W_z x_t,   W_z = softmax over input pixels of logits L_z     (B, K, 3, s*s), every code
    err_z  = mean over pixels of (pred_z - x_t+1)^2                        (B, K)
    z_t    = argmin_z err_z                                                the label Q-learning uses
    loss   = (1 - eps) * min_z err_z + eps * mean_z err_z                  (relaxed best-of-K)

Each code is a *warp*: every output pixel is a convex combination of the current frame's pixels, the same
for every frame (an ego-motion moves what is in view; a step forward and a turn are warps of the view).
Only the winning code learns from a transition (eps > 0 pulls the others a little towards the mean), so the
codes specialise to the distinct ways the view moves.

What LAQ does, as we read it (from the paper, no code consulted): a forward model (a network) predicts the
next observation, or its features, from the current one for each of K latents, trained with the minimum
over latents of the prediction error; the argmin labels the transition and Q-learning runs over the
latents. Where ours differs:

- the forward model is a per-code warp of the pooled frame, not a network of the frame. On the branching
  world's videos (seed 0), whose tours repeat the same transitions a hundred times and whose states are
  mostly followed by one move, two richer models were tried first. A network (a ResNet trunk, the code
  entering by FiLM, a conv or an MLP decoder) split the transitions by state, not by move: K = 3 reached
  a best-map accuracy of 0.73-0.79. A free linear map of the pooled frame per code memorised frequent
  transitions (codes winning exactly the 100 or 300 repeats of one transition, new content included):
  K = 3 0.72, K = 32 0.87 (H(A|Z) 0.40 bits). A warp can neither predict the content that comes into view
  nor tell one state from another, so the only thing a code can specialise to is how the view moves: with
  it K = 3, 8 and 32 refine the three moves exactly there (tests/test_labels_latent.py;
  results/latent_actions/).
- the target is the frame itself, pooled to `target_size` px (a fixed target that cannot collapse, as a
  learnt feature target can; pooling keeps the large structure, the shift of a turn and the zoom of a step).
- relaxed best-of-K (`eps`, as in Rupprecht et al. 2017, multiple hypothesis prediction) and restarts:
  every `restart_every` steps (in the first 80% of training) the least useful code (the least the
  transitions it wins would lose by going to their second-best code; a code that won nothing is
  worth 0) is restarted as a jittered copy of the code with the largest summed error, when its use is
  below `restart_ratio` times that error. Without them codes stay where the first steps left them, e.g.
  two codes splitting FORWARD by what comes into view while one code takes both turns.
- codes that win no transition of the labelled store are dropped and the rest numbered by how often they
  win (`compact_codes`, in the labels stage), so the Q-network has one head per latent the data has (no
  head that no transition trains, whose value the Q-target's max would still read).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping, Sequence, Sized
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import lightning.pytorch as pl
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from torch.utils.data import DataLoader, Dataset, RandomSampler

from vlv.checkpoints import load_checkpoint
from vlv.data.datasets import PairDataset
from vlv.data.parallel import loader_context
from vlv.labels.refinement import refinement
from vlv.labels.trunk import Normalize
from vlv.sim.classes import NUM_MOVE_ACTIONS

if TYPE_CHECKING:
    from lightning.fabric.utilities.data import AttributeDict

CKPT_NAME = "latent.ckpt"
MODEL_KEYS = ("k", "target_size", "eps", "restart_every", "restart_ratio", "init_noise", "lr")
RESTART_UNTIL = 0.8  # restarts stop after this share of the training steps, so every code ends trained


class LatentActionModel(pl.LightningModule):
    """f(I_t, z): uint8 frames (B, 3, H, W) -> next-frame predictions (B, K, 3, s*s) for the K codes."""

    if TYPE_CHECKING:  # save_hyperparameters() fills an AttributeDict (Lightning types any mapping)
        @property
        def hparams(self) -> AttributeDict: ...

    def __init__(
        self,
        k: int = 8,
        target_size: int = 16,
        eps: float = 0.05,
        restart_every: int = 100,
        restart_ratio: float = 0.5,
        init_noise: float = 1.0,
        lr: float = 1e-2,
    ) -> None:
        super().__init__()
        if int(k) < 1:
            raise ValueError(f"actions.k={k} is invalid: expected at least 1 latent action")
        if not 0.0 <= float(eps) < 1.0:
            raise ValueError(f"actions.eps={eps} is invalid: expected a share in [0, 1)")
        if int(target_size) < 2:
            raise ValueError(f"actions.target_size={target_size} is invalid: expected pixels >= 2")
        self.save_hyperparameters()
        self.k, self.size = int(k), int(target_size)
        self.normalize = Normalize()
        n = self.size**2
        # logits of each code's warp, starting near the copy (identity) with noise that breaks the symmetry
        eye = math.log(n) * torch.eye(n)
        noise = float(init_noise) * torch.randn(self.k, n, n)
        self.warp_logits = nn.Parameter(eye.expand(self.k, n, n) + noise)           # (K, n, n)
        # per code, over the current restart window: transitions won, their summed error, and what they would
        # lose by going to their second-best code (the code's use); not weights, so not in the state dict
        self.wins = torch.zeros(self.k, dtype=torch.long)
        self.err_sum = torch.zeros(self.k, dtype=torch.float64)
        self.use_sum = torch.zeros(self.k, dtype=torch.float64)
        self.restarts = 0

    def target(self, frames: torch.Tensor) -> torch.Tensor:
        """uint8 (B, 3, H, W) or (B, H, W, 3) -> the normalised frame pooled to s x s: (B, 3, s*s)."""
        return F.adaptive_avg_pool2d(self.normalize(frames), self.size).flatten(2)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """uint8 (B, 3, H, W) -> each code's prediction of the next frame's target (B, K, 3, s*s)."""
        x = self.target(obs)                                           # (B, 3, n)
        warps = self.warp_logits.softmax(dim=-1)                       # (K, n, n): rows sum to 1
        return torch.einsum("kmn,bcn->bkcm", warps, x)                 # (B, K, 3, n)

    def errors(self, obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """Each code's mean squared prediction error of the transition: (B, K)."""
        pred = self(obs)                                               # (B, K, 3, n)
        target = self.target(next_obs).unsqueeze(1)                    # (B, 1, 3, n)
        return (pred - target).pow(2).mean(dim=(2, 3))                 # (B, K)

    def training_step(self, batch: Mapping[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        err = self.errors(batch["obs"], batch["next_obs"])            # (B, K)
        best, code = err.min(dim=1)                                    # (B,): the winner per transition
        eps = float(self.hparams.eps)
        loss = (1.0 - eps) * best.mean() + eps * err.mean()
        self._record(err.detach(), code.detach())
        b = len(code)
        self.log_dict({"train/loss": loss, "train/best_err": best.mean(),
                       "train/codes_in_batch": float(code.unique().numel())}, prog_bar=True, batch_size=b)
        return loss

    def _record(self, err: torch.Tensor, code: torch.Tensor) -> None:
        """Add one batch's wins, errors and uses to the restart window."""
        code = code.cpu()
        two = err.topk(2, dim=1, largest=False).values.cpu().double() if self.k > 1 else \
            err.cpu().double().repeat(1, 2)                             # (B, 2): best, second best
        self.wins += torch.bincount(code, minlength=self.k)
        self.err_sum.index_add_(0, code, two[:, 0])
        self.use_sum.index_add_(0, code, two[:, 1] - two[:, 0])

    def on_train_batch_end(self, outputs: Any, batch: Any, batch_idx: int) -> None:
        every, step = int(self.hparams.restart_every), int(self.global_step)
        max_steps = int(self.trainer.max_steps) if self._trainer is not None else -1
        if every > 0 and step % every == 0:
            if max_steps < 0 or step <= RESTART_UNTIL * max_steps:
                self.restart_code()
            self.wins.zero_()
            self.err_sum.zero_()
            self.use_sum.zero_()

    @torch.no_grad()
    def restart_code(self) -> bool:
        """Restart the least useful code of the window as a jittered copy of the code with the largest
        summed error, if its use is below `restart_ratio` times that error; True if one was restarted."""
        if self.k < 2 or int(self.wins.sum()) == 0:
            return False
        low, high = int(self.use_sum.argmin()), int(self.err_sum.argmax())
        if low == high or self.use_sum[low] >= float(self.hparams.restart_ratio) * self.err_sum[high]:
            return False
        src = self.warp_logits[high]
        self.warp_logits[low] = src + 0.1 * torch.randn_like(src)
        self.restarts += 1
        return True

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=float(self.hparams.lr))


def build_latent(cfg: Mapping[str, Any]) -> LatentActionModel:
    """An untrained LatentActionModel from the `actions` config group's model keys."""
    return LatentActionModel(**{k: cfg[k] for k in MODEL_KEYS if k in cfg})


def fit_latent(
    model: LatentActionModel,
    pairs: Dataset | Sequence[Mapping[str, torch.Tensor]],
    steps: int,
    batch: int,
    seed: int,
    trainer_cfg: Mapping[str, Any] | None = None,
    logger: Any = False,
    num_workers: int = 0,
) -> float:
    """Train `model` for `steps` mini-batches of `batch` pairs drawn with replacement from `pairs` (items
    with `obs` and `next_obs`); returns the seconds it took. The model ends in eval mode."""
    data = cast(Dataset, pairs)  # a list of items serves as a map-style dataset
    if len(cast(Sized, data)) == 0:
        raise ValueError("no frame pairs to learn latent actions from")
    g = torch.Generator().manual_seed(int(seed))
    sampler = RandomSampler(cast(Sized, data), replacement=True, num_samples=int(steps) * int(batch),
                            generator=g)
    loader = DataLoader(data, batch_size=int(batch), sampler=sampler, drop_last=True,
                        num_workers=int(num_workers), persistent_workers=num_workers > 0,
                        multiprocessing_context=loader_context(int(num_workers)))
    targs = dict(trainer_cfg or {})
    targs.setdefault("enable_progress_bar", False)
    trainer = pl.Trainer(max_steps=int(steps), max_epochs=-1, logger=logger, enable_checkpointing=False,
                         enable_model_summary=False, **targs)
    t0 = time.perf_counter()
    trainer.fit(model, loader)
    model.eval()
    return time.perf_counter() - t0


def _as_tensor(x: np.ndarray | torch.Tensor) -> torch.Tensor:
    return x if isinstance(x, torch.Tensor) else torch.from_numpy(np.array(x))  # copy: memmaps are read-only


@torch.no_grad()
def assign_latents(
    model: LatentActionModel,
    obs: np.ndarray | torch.Tensor,
    next_obs: np.ndarray | torch.Tensor,
    batch_size: int = 256,
) -> tuple[np.ndarray, np.ndarray]:
    """The latent action of each pair (the code that predicts it best) and its margin: uint8 (N,3,H,W) or
    (N,H,W,3) pairs -> (code int64 (N,), margin float32 (N,) = 1 - best error / second-best error)."""
    if len(obs) != len(next_obs):
        raise ValueError(f"obs and next_obs differ in length: {len(obs)} vs {len(next_obs)}")
    model.eval()
    device = next(model.parameters()).device
    codes, margins = [], []
    for i in range(0, len(obs), batch_size):
        err = model.errors(_as_tensor(obs[i : i + batch_size]).to(device),
                           _as_tensor(next_obs[i : i + batch_size]).to(device))       # (b, K)
        if model.k > 1:
            two = err.topk(2, dim=1, largest=False).values                             # (b, 2)
            margin = 1.0 - two[:, 0] / two[:, 1].clamp(min=1e-12)
        else:
            margin = torch.ones(len(err))
        codes.append(err.argmin(1).cpu().numpy())
        margins.append(margin.cpu().numpy())
    if not codes:
        return np.zeros(0, np.int64), np.zeros(0, np.float32)
    return np.concatenate(codes).astype(np.int64), np.concatenate(margins).astype(np.float32)


def compact_codes(codes: np.ndarray, k: int) -> tuple[np.ndarray, list[int]]:
    """Drop the codes no transition uses and number the rest by how often they win (ties: lower code
    first): (labels (N,) in [0, used), order) where order[label] is the model's code."""
    counts = np.bincount(np.asarray(codes, np.int64), minlength=int(k))
    order = [int(z) for z in sorted(np.flatnonzero(counts), key=lambda z: (-counts[z], z))]
    lookup = np.full(int(k), -1, np.int64)
    lookup[order] = np.arange(len(order))
    return lookup[np.asarray(codes, np.int64)], order


def train_latent(
    store: Any,
    cfg: Mapping[str, Any],
    trainer_cfg: Mapping[str, Any] | None,
    out_dir: str | Path,
    logger: Any = None,
) -> Path:
    """Learn K latent actions from the consecutive frames of a frame store (no actions read); returns
    `<out_dir>/latent.ckpt` (written atomically) and writes `<out_dir>/latent_metrics.json`: how many
    codes win on up to `eval_pairs` pairs, their shares, and, where the store has true actions (V_syn),
    the refinement of the true actions by the latents (`vlv.labels.refinement`).

    `cfg` keys: steps, batch, view, num_workers, eval_pairs, seed and the model keys of `build_latent`.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    seed = int(cfg["seed"])
    pl.seed_everything(seed, workers=True, verbose=False)
    pairs = PairDataset(store, view=int(cfg["view"]))
    model = build_latent(cfg)
    if logger is None:
        logger = pl.loggers.CSVLogger(str(out_dir), name="latent_logs")
    seconds = fit_latent(model, pairs, int(cfg["steps"]), int(cfg["batch"]), seed, trainer_cfg, logger,
                         int(cfg["num_workers"]))
    tmp = out_dir / f".{CKPT_NAME}.tmp"
    torch.save({"state_dict": model.state_dict(), "hyper_parameters": dict(model.hparams),
                "vlv_latent": 1}, tmp)
    os.replace(tmp, out_dir / CKPT_NAME)
    n_eval = min(len(pairs), int(cfg["eval_pairs"]))
    idx = np.sort(np.random.default_rng(seed).choice(len(pairs), size=n_eval, replace=False))
    items = [pairs[int(i)] for i in idx]
    metrics: dict[str, Any] = {"k": model.k, "steps": int(cfg["steps"]), "train_pairs": len(pairs),
                               "train_seconds": round(seconds, 1), "restarts": model.restarts,
                               "eval_pairs": n_eval}
    if items:
        obs = torch.stack([it["obs"] for it in items])
        nxt = torch.stack([it["next_obs"] for it in items])
        codes, _ = assign_latents(model, obs, nxt)
        counts = np.bincount(codes, minlength=model.k)
        metrics["codes_used"] = int((counts > 0).sum())
        metrics["code_share"] = (counts / counts.sum()).round(4).tolist()
        true = np.array([int(it["action"]) for it in items])
        known = (true >= 0) & (true < NUM_MOVE_ACTIONS)
        if known.any():
            metrics["refinement"] = refinement(true[known], codes[known], NUM_MOVE_ACTIONS, model.k)
    tmpj = out_dir / ".latent_metrics.json.tmp"
    tmpj.write_text(json.dumps(metrics, indent=2))
    os.replace(tmpj, out_dir / "latent_metrics.json")
    return out_dir / CKPT_NAME


def load_latent(path: str | Path, map_location: str | torch.device = "cpu") -> LatentActionModel:
    """Load a checkpoint of `train_latent` (the file, or a folder holding latent.ckpt), in eval mode."""
    path = Path(path)
    if path.is_dir():
        path = path / CKPT_NAME
    ckpt = load_checkpoint(path, "latent action model checkpoint", map_location)
    try:
        model = LatentActionModel(**ckpt["hyper_parameters"])
        model.load_state_dict(ckpt["state_dict"])
    except (KeyError, RuntimeError, TypeError) as e:
        raise ValueError(f"{path} is not a compatible latent action model checkpoint: {e}") from e
    return model.eval()
