"""Semantic segmentation networks for our detector: per pixel logits over 6 classes (0 = other, 1..5 =
target classes, the simulator's segmentation ids of `vlv.sim.classes`).

- `unet`: a small U-Net of our own made of torchvision `BasicBlock`s (fast on a CPU at 48-96 px);
- `lraspp`: torchvision's `lraspp_mobilenet_v3_large` (random init, no download);
- `trunk`: the value learners' ResNet-18 trunk (`vlv.labels.trunk.ResNetTrunk`) with a small head, for
  pretraining that trunk (`vlv.labels.pretrain`): its `trunk` weights then initialise a Q-network.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F
from torchvision.models.resnet import BasicBlock
from torchvision.models.segmentation import lraspp_mobilenet_v3_large

from vlv.labels.trunk import ResNetTrunk
from vlv.sim.classes import NUM_CLASSES

NUM_SEG_CLASSES = NUM_CLASSES + 1  # background/other + the five targets
ARCHS = ("unet", "lraspp", "trunk")


def _stage(in_ch: int, out_ch: int, stride: int) -> nn.Sequential:
    down = None
    if stride != 1 or in_ch != out_ch:
        down = nn.Sequential(nn.Conv2d(in_ch, out_ch, 1, stride=stride, bias=False), nn.BatchNorm2d(out_ch))
    return nn.Sequential(BasicBlock(in_ch, out_ch, stride, down), BasicBlock(out_ch, out_ch))


class SmallUNet(nn.Module):
    """A stem (stride `stem_stride`), an encoder of `depth` residual stages (each halves the resolution,
    doubles the channels), a decoder that upsamples and merges the skip connections; logits are
    upsampled (bilinear) to full resolution (B, classes, H, W)."""

    def __init__(self, width: int = 16, depth: int = 3, num_classes: int = NUM_SEG_CLASSES,
                 stem_stride: int = 2) -> None:
        super().__init__()
        if depth < 1:
            raise ValueError(f"detector depth must be >= 1, got {depth}")
        if stem_stride not in (1, 2):
            raise ValueError(f"detector stem_stride must be 1 or 2, got {stem_stride}")
        self.stem = nn.Sequential(nn.Conv2d(3, width, 3, stride=stem_stride, padding=1, bias=False),
                                  nn.BatchNorm2d(width), nn.ReLU(inplace=True))
        chans = [width * 2**i for i in range(depth + 1)]
        self.down = nn.ModuleList(_stage(chans[i], chans[i + 1], 2) for i in range(depth))
        self.up = nn.ModuleList(_stage(chans[i + 1] + chans[i], chans[i], 1) for i in reversed(range(depth)))
        self.classifier = nn.Conv2d(width, num_classes, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        size = x.shape[-2:]
        skips = [self.stem(x)]
        for d in self.down:
            skips.append(d(skips[-1]))
        y = skips.pop()
        for u in self.up:
            s = skips.pop()
            y = F.interpolate(y, size=s.shape[-2:], mode="bilinear", align_corners=False)
            y = u(torch.cat([y, s], 1))
        y = self.classifier(y)
        if y.shape[-2:] != size:
            y = F.interpolate(y, size=size, mode="bilinear", align_corners=False)
        return y


class LRASPP(nn.Module):
    """torchvision's LR-ASPP MobileNetV3-Large, returning the `out` logits only."""

    def __init__(self, num_classes: int = NUM_SEG_CLASSES) -> None:
        super().__init__()
        self.net = lraspp_mobilenet_v3_large(weights=None, weights_backbone=None, num_classes=num_classes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)["out"]


class TrunkSegNet(nn.Module):
    """`ResNetTrunk(layers=depth, width)` (stride 2**(depth+1)), a 3x3 conv with 64 channels and a 1x1
    classifier; logits are upsampled (bilinear) to full resolution (B, classes, H, W). Coarse masks, but
    the point is the trunk: it learns what the five classes and their rooms look like."""

    def __init__(self, width: int = 16, depth: int = 3, num_classes: int = NUM_SEG_CLASSES) -> None:
        super().__init__()
        self.trunk = ResNetTrunk(layers=depth, width=width)
        self.head = nn.Sequential(nn.Conv2d(self.trunk.out_channels, 64, 3, padding=1), nn.ReLU(inplace=True),
                                  nn.Conv2d(64, num_classes, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.head(self.trunk(x))
        return F.interpolate(y, size=x.shape[-2:], mode="bilinear", align_corners=False)


def build_segnet(arch: str = "unet", width: int = 16, depth: int = 3, stem_stride: int = 2,
                 num_classes: int = NUM_SEG_CLASSES) -> nn.Module:
    """A segmentation network by name (`unet`, `lraspp` or `trunk`) with `num_classes` output channels."""
    if arch == "trunk":
        return TrunkSegNet(width, depth, num_classes)
    if arch == "unet":
        return SmallUNet(width, depth, num_classes, stem_stride=stem_stride)
    if arch == "lraspp":
        return LRASPP(num_classes)
    raise ValueError(f"unknown detector arch {arch!r}; choose one of {ARCHS}")
