"""ResNet-18 trunks built from torchvision's `BasicBlock`, with a width and a depth that config sets.

`width=64, layers=4` is exactly torchvision's ResNet-18 up to `layer4` (same parameter names), so an
ImageNet state dict saved from `torchvision.models.resnet18` loads into it (`load_trunk_weights`).
Smaller settings (`width=32, layers=3`) keep the CPU default fast.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn
from torchvision.models.resnet import BasicBlock

from vlv.checkpoints import load_checkpoint
from vlv.data.tensors import to_chw

# ImageNet statistics: torchvision's ResNet weights expect inputs normalised with these.
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class Normalize(nn.Module):
    """uint8 (B,3,H,W) in [0,255] -> float, ImageNet-normalised, on the module's device."""

    mean: torch.Tensor  # buffers (register_buffer)
    std: torch.Tensor

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1) * 255.0, persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1) * 255.0, persistent=False)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        x = to_chw(images).to(self.mean.device, non_blocking=True).float()
        return (x - self.mean) / self.std


class ResNetTrunk(nn.Module):
    """The stem and the first `layers` stages of a ResNet-18 whose first stage has `width` channels.

    Output: (B, width * 2**(layers-1), H/2**(layers+1), W/2**(layers+1)) feature maps.
    """

    def __init__(self, layers: int = 4, width: int = 64) -> None:
        super().__init__()
        if not 1 <= int(layers) <= 4:
            raise ValueError(f"trunk_layers must be in 1..4 (ResNet-18 has 4 stages), got {layers}")
        if int(width) < 4:
            raise ValueError(f"trunk width must be >= 4 channels, got {width}")
        self.layers, self.width = int(layers), int(width)
        self.conv1 = nn.Conv2d(3, width, kernel_size=7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(kernel_size=3, stride=2, padding=1)
        in_ch = width
        for i in range(self.layers):
            out_ch = width * 2**i
            stride = 1 if i == 0 else 2
            down = None
            if stride != 1 or in_ch != out_ch:
                down = nn.Sequential(
                    nn.Conv2d(in_ch, out_ch, kernel_size=1, stride=stride, bias=False), nn.BatchNorm2d(out_ch)
                )
            stage = nn.Sequential(BasicBlock(in_ch, out_ch, stride, down), BasicBlock(out_ch, out_ch))
            self.add_module(f"layer{i + 1}", stage)
            in_ch = out_ch
        self.out_channels = in_ch

    def stages(self) -> list[nn.Module]:
        return [getattr(self, f"layer{i + 1}") for i in range(self.layers)]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        for stage in self.stages():
            x = stage(x)
        return x


def load_trunk_weights(trunk: ResNetTrunk, path: str | Path) -> None:
    """Load a ResNet-18 state dict (e.g. saved from `torchvision.models.resnet18`) into `trunk`.

    Keys of stages the trunk does not have (and `fc.*`) are ignored; a missing file, a missing key or a
    shape that does not fit raises an error naming the path and the key.
    """
    path = Path(path)
    state = load_checkpoint(path, "pretrained trunk weights")
    if isinstance(state, dict) and "state_dict" in state and isinstance(state["state_dict"], dict):
        state = state["state_dict"]
    if not isinstance(state, dict):
        raise ValueError(f"{path} does not hold a state dict (got {type(state).__name__})")
    own = trunk.state_dict()
    missing = [k for k in own if k not in state]
    if missing:
        raise ValueError(f"{path} is not a ResNet-18 state dict for this trunk: missing keys {missing[:5]}")
    for k, v in own.items():
        if tuple(state[k].shape) != tuple(v.shape):
            raise ValueError(
                f"{path}: key {k!r} has shape {tuple(state[k].shape)}, the trunk needs {tuple(v.shape)} "
                f"(trunk width={trunk.width}; ImageNet ResNet-18 weights need width=64)"
            )
    trunk.load_state_dict({k: state[k] for k in own}, strict=True)
