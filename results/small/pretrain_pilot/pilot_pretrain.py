"""Pilot: pretrain the QNet's small ResNet trunk (width 16, 3 stages) on segmentation of E_train renders."""
import sys, time
import numpy as np, torch
from torch import nn
import torch.nn.functional as F
from vlv.labels.detector_data import render_detector_set
from vlv.labels.trunk import ResNetTrunk, Normalize
torch.manual_seed(0)
torch.set_num_threads(2)
t0 = time.time()
imgs, labs = render_detector_set(0, "train", 15, int(sys.argv[2]), 64, seed=0, look_at_prob=0.7, renderer="tiny")
print("rendered", imgs.shape, labs.shape, labs.dtype, np.bincount(labs.ravel(), minlength=6) / labs.size, time.time() - t0, flush=True)
trunk = ResNetTrunk(layers=3, width=16)
head = nn.Sequential(nn.Conv2d(trunk.out_channels, 64, 3, padding=1), nn.ReLU(), nn.Conv2d(64, 6, 1))
norm = Normalize()
params = list(trunk.parameters()) + list(head.parameters())
opt = torch.optim.AdamW(params, lr=2e-3, weight_decay=1e-4)
freq = np.bincount(labs.ravel(), minlength=6) / labs.size
w = torch.tensor(np.minimum((freq[0] / freq) ** 0.5, 5.0), dtype=torch.float32)
X = torch.from_numpy(imgs).permute(0, 3, 1, 2).contiguous() if imgs.shape[-1] == 3 else torch.from_numpy(imgs)
Y = torch.from_numpy(labs.astype(np.int64))
n = len(X); steps = int(sys.argv[1]) if len(sys.argv) > 1 else 1500
for step in range(steps):
    idx = torch.randint(0, n - 300, (32,))
    x, y = X[idx], Y[idx]
    flip = torch.rand(32) < 0.5
    x = torch.where(flip[:, None, None, None], x.flip(-1), x); y = torch.where(flip[:, None, None], y.flip(-1), y)
    logits = F.interpolate(head(trunk(norm(x))), size=y.shape[-2:], mode="bilinear", align_corners=False)
    loss = F.cross_entropy(logits, y, weight=w)
    opt.zero_grad(); loss.backward(); opt.step()
    if step % 250 == 0 or step == steps - 1:
        with torch.no_grad():
            trunk.eval(); head.eval()
            xv, yv = X[-300:], Y[-300:]
            lv = F.interpolate(head(trunk(norm(xv))), size=yv.shape[-2:], mode="bilinear", align_corners=False)
            pred = lv.argmax(1)
            ious = [((pred == c) & (yv == c)).sum().item() / max(1, ((pred == c) | (yv == c)).sum().item()) for c in range(6)]
            trunk.train(); head.train()
        print(f"step {step} loss {loss.item():.3f} val IoU {np.round(ious, 3).tolist()} t={time.time()-t0:.0f}s", flush=True)
torch.save(trunk.state_dict(), "/tmp/pt/trunk16.pt")
print("saved", time.time() - t0)
