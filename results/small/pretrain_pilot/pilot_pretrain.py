"""Pilot: pretrain the QNet's small ResNet trunk (width 16, 3 stages) on segmentation of E_train renders.

Usage: python pilot_pretrain.py STEPS RENDERS (the pilot ran 8000 10000); writes /tmp/pt/trunk16.pt.
`pretrain=seg` (`vlv.labels.pretrain`) is the landed version of this recipe.
"""

import sys
import time

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from vlv.labels.detector_data import render_detector_set
from vlv.labels.trunk import Normalize, ResNetTrunk

torch.manual_seed(0)
torch.set_num_threads(2)
t0 = time.time()
imgs, labs = render_detector_set(0, "train", 15, int(sys.argv[2]), 64, seed=0, look_at_prob=0.7,
                                 renderer="tiny")
freq = np.bincount(labs.ravel(), minlength=6) / labs.size
print("rendered", imgs.shape, labs.shape, labs.dtype, freq, time.time() - t0, flush=True)
trunk = ResNetTrunk(layers=3, width=16)
head = nn.Sequential(nn.Conv2d(trunk.out_channels, 64, 3, padding=1), nn.ReLU(), nn.Conv2d(64, 6, 1))
norm = Normalize()
params = list(trunk.parameters()) + list(head.parameters())
opt = torch.optim.AdamW(params, lr=2e-3, weight_decay=1e-4)
w = torch.tensor(np.minimum((freq[0] / freq) ** 0.5, 5.0), dtype=torch.float32)   # rarer classes weigh more
X = torch.from_numpy(imgs).permute(0, 3, 1, 2).contiguous() if imgs.shape[-1] == 3 else torch.from_numpy(imgs)
Y = torch.from_numpy(labs.astype(np.int64))
n = len(X)
steps = int(sys.argv[1]) if len(sys.argv) > 1 else 1500


def seg_logits(x: torch.Tensor, size: torch.Size) -> torch.Tensor:
    return F.interpolate(head(trunk(norm(x))), size=size, mode="bilinear", align_corners=False)


for step in range(steps):
    idx = torch.randint(0, n - 300, (32,))                  # the last 300 renders are held out
    x, y = X[idx], Y[idx]
    flip = torch.rand(32) < 0.5
    x = torch.where(flip[:, None, None, None], x.flip(-1), x)
    y = torch.where(flip[:, None, None], y.flip(-1), y)
    loss = F.cross_entropy(seg_logits(x, y.shape[-2:]), y, weight=w)
    opt.zero_grad()
    loss.backward()
    opt.step()
    if step % 250 == 0 or step == steps - 1:
        with torch.no_grad():
            trunk.eval()
            head.eval()
            xv, yv = X[-300:], Y[-300:]
            pred = seg_logits(xv, yv.shape[-2:]).argmax(1)
            ious = [((pred == c) & (yv == c)).sum().item() / max(1, ((pred == c) | (yv == c)).sum().item())
                    for c in range(6)]
            trunk.train()
            head.train()
        iou, took = np.round(ious, 3).tolist(), time.time() - t0
        print(f"step {step} loss {loss.item():.3f} val IoU {iou} t={took:.0f}s", flush=True)
torch.save(trunk.state_dict(), "/tmp/pt/trunk16.pt")
print("saved", time.time() - t0)
