"""The mini-batch loop the studies' small supervised fits share: AdamW with a cosine schedule, a fresh
shuffle of the training indices each epoch, and the weights of the epoch with the best held-out score."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm


@dataclass
class BestEpoch:
    score: float          # the best held-out score
    epoch: int            # the epoch that reached it (its weights are loaded)
    history: list[float]  # the held-out score after each epoch
    cpu_s: float          # CPU seconds of the fit


def fit_best_epoch(net: nn.Module, train_loss: Callable[[torch.Tensor], torch.Tensor],
                   val_score: Callable[[], float], train_idx: np.ndarray, *, maximize: bool, epochs: int,
                   batch: int, lr: float, seed: int, desc: str, progress: bool) -> BestEpoch:
    """Train `net` for `epochs` on mini-batches of `train_idx` (`train_loss(indices)` gives a batch's loss;
    a last batch of fewer than 2 is skipped), score it after each epoch with `val_score()` (eval mode, no
    gradient), and leave it in eval mode with the weights of the best-scoring epoch."""
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs)
    rng = np.random.default_rng(seed)
    best_score, best_epoch, best_state = (-math.inf if maximize else math.inf), -1, {}
    history = []
    t0 = time.process_time()
    for ep in tqdm(range(epochs), desc=desc, disable=not progress, leave=False):
        net.train()
        order = rng.permutation(train_idx)
        for i in range(0, len(order), batch):
            b = torch.from_numpy(order[i:i + batch])
            if len(b) < 2:
                continue
            loss = train_loss(b)
            opt.zero_grad()
            loss.backward()
            opt.step()
        sched.step()
        net.eval()
        with torch.no_grad():
            score = float(val_score())
        history.append(score)
        if (score > best_score) if maximize else (score < best_score):
            best_score, best_epoch = score, ep
            best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
    net.load_state_dict(best_state)
    net.eval()
    return BestEpoch(best_score, best_epoch, history, time.process_time() - t0)
