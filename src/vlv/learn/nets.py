"""Networks of the value learners: image normalisation, the ResNet-18 trunk, the Q-network.

The paper's Q-network (supplementary S4 item 4): ResNet-18 with its last block (`layer4`) and
everything after it removed, then a 3x3 convolution with 64 channels, then fully connected layers
of sizes 512, 256 and 15, the 15 outputs reshaped to (3 actions, 5 classes).

`arch="paper"` is exactly that (torchvision parameter names, so an ImageNet state dict loads);
`arch="small"` keeps the same layout with a narrower trunk (`width` channels in its first stage,
default 16) so a 64 px CPU run is fast. Both come from `vlv.labels.trunk.ResNetTrunk`, which builds
ResNet-18 stages from torchvision's `BasicBlock`.

360-degree input (`views=4`): images carry the 4 views stacked on channels (B, 12, H, W). Each view
goes through the *shared* trunk (so pretrained RGB weights still apply), and the 4 feature maps are
concatenated on channels before the 3x3 convolution, which therefore sees all directions at once
(`fusion="early"`, the default). With `fusion="late"` each view also goes through the shared 3x3
convolution on its own and the 4 flattened feature maps are concatenated before the FC layers, so each
view keeps the 64 channels a single-view network has instead of a quarter of them.
"""

from __future__ import annotations

from pathlib import Path
from typing import cast

import torch
from torch import nn

from vlv.labels.trunk import IMAGENET_MEAN, IMAGENET_STD, ResNetTrunk, load_trunk_weights
from vlv.sim.classes import NUM_CLASSES, NUM_MOVE_ACTIONS

ARCHS = ("small", "paper")


def to_float(images: torch.Tensor, device: torch.device | str | None = None) -> torch.Tensor:
    """uint8 (B, 3*V, H, W) -> float32 ImageNet-normalised, converted on `device` (default: where it is).

    Moving the uint8 tensor first and converting there sends 4x fewer bytes to a GPU.
    """
    if images.dtype != torch.uint8:
        raise ValueError(f"images must be uint8 (B, C, H, W), got dtype {images.dtype}")
    if images.ndim != 4 or images.shape[1] % 3 != 0:
        raise ValueError(f"images must be (B, 3*views, H, W), got shape {tuple(images.shape)}")
    x = images.to(device, non_blocking=True) if device is not None else images
    views = x.shape[1] // 3
    mean = torch.tensor(IMAGENET_MEAN, device=x.device).repeat(views).view(1, -1, 1, 1) * 255.0
    std = torch.tensor(IMAGENET_STD, device=x.device).repeat(views).view(1, -1, 1, 1) * 255.0
    return (x.float() - mean) / std


def make_trunk(arch: str, width: int = 16, pretrained_path: str | Path | None = None) -> ResNetTrunk:
    """ResNet-18 minus its last block (`paper`: width 64) or a narrower copy (`small`: `width` channels).

    `pretrained_path`: a local ResNet-18 state dict (`torch.load(weights_only=True)`); a missing file or
    keys/shapes that do not fit raise FileNotFoundError / ValueError naming the path and key.
    """
    if arch not in ARCHS:
        raise ValueError(f"unknown arch {arch!r}; expected one of {ARCHS}")
    trunk = ResNetTrunk(layers=3, width=64 if arch == "paper" else int(width))
    if pretrained_path:
        load_trunk_weights(trunk, pretrained_path)
    return trunk


FUSIONS = ("early", "late")  # where a 360-degree network joins its views: before or after the head's conv


class QNet(nn.Module):
    """uint8 images (B, 3*views, H, W) -> Q values (B, n_actions, n_classes).

    `n_actions=1` gives a state-value net V(I, c) (used by TD(0) and Monte Carlo policy evaluation).
    The flattened size after the 3x3 conv depends on `image_size`, fixed at construction.
    """

    def __init__(
        self,
        arch: str = "small",
        width: int = 16,
        image_size: int = 64,
        views: int = 1,
        n_actions: int = NUM_MOVE_ACTIONS,
        n_classes: int = NUM_CLASSES,
        pretrained_path: str | Path | None = None,
        head_channels: int = 64,
        fc: tuple[int, int] = (512, 256),
        fusion: str = "early",
        freeze_trunk: bool = False,
    ) -> None:
        super().__init__()
        if views not in (1, 4):
            raise ValueError(f"views must be 1 or 4, got {views}")
        if fusion not in FUSIONS:
            raise ValueError(f"fusion must be one of {FUSIONS}, got {fusion!r}")
        if int(image_size) < 8:
            raise ValueError(f"image_size must be >= 8 pixels, got {image_size}")
        self.image_size, self.views = int(image_size), int(views)
        self.n_actions, self.n_classes = int(n_actions), int(n_classes)
        self.late = fusion == "late" and self.views > 1
        self.trunk = make_trunk(arch, width, pretrained_path)
        self.frozen = bool(freeze_trunk)
        if self.frozen:  # the trunk as it starts (pretrained), never trained: its BatchNorm in eval mode
            self.trunk.requires_grad_(False)
        c = self.trunk.out_channels * (1 if self.late else self.views)
        self.conv = nn.Sequential(nn.Conv2d(c, head_channels, 3, padding=1), nn.ReLU(inplace=True))
        with torch.no_grad():  # the feature map size at this image size (eval: leave BN statistics alone)
            probe = self.trunk.eval()(torch.zeros(1, 3, self.image_size, self.image_size))
        self.trunk.train(not self.frozen)
        # what trunk_features gives per image: (V, F, h, w)
        self.feature_shape = (self.views, self.trunk.out_channels, probe.shape[2], probe.shape[3])
        flat = head_channels * probe.shape[2] * probe.shape[3] * (self.views if self.late else 1)
        self.head = nn.Sequential(
            nn.Flatten(),
            nn.Linear(flat, fc[0]), nn.ReLU(inplace=True),
            nn.Linear(fc[0], fc[1]), nn.ReLU(inplace=True),
            nn.Linear(fc[1], self.n_actions * self.n_classes),
        )

    def check_images(self, images: torch.Tensor) -> None:
        """Raise a ValueError naming what is wrong with a batch of input images."""
        want = (3 * self.views, self.image_size, self.image_size)
        if images.ndim != 4 or tuple(images.shape[1:]) != want:
            raise ValueError(f"expected images of shape (B, {want[0]}, {want[1]}, {want[2]}) "
                             f"(views={self.views}, image_size={self.image_size}), got {tuple(images.shape)}")

    def train(self, mode: bool = True) -> QNet:
        super().train(mode)
        if self.frozen:
            self.trunk.eval()
        return self

    def trunk_features(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 images (B, 3V, H, W) -> the trunk's feature maps (B, V, F, h, w), one view at a time
        through the shared trunk (no gradient when the trunk is frozen)."""
        self.check_images(images)
        conv0 = cast(nn.Conv2d, self.conv[0])
        x = to_float(images, conv0.weight.device)             # (B, 3V, H, W) float
        if conv0.weight.is_contiguous(memory_format=torch.channels_last):
            x = x.contiguous(memory_format=torch.channels_last)
        b = x.shape[0]
        with torch.set_grad_enabled(torch.is_grad_enabled() and not self.frozen):
            f = self.trunk(x.reshape(b * self.views, 3, *x.shape[2:]))  # (B*V, F, h, w), shared trunk
        return f.reshape(b, self.views, *f.shape[1:])

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 images (B, 3V, H, W), or the trunk's float features of them (B, V, F, h, w), as a frozen
        trunk's learner trains on -> Q values (B, A, C)."""
        if images.dtype == torch.uint8:
            f = self.trunk_features(images)
        elif tuple(images.shape[1:]) == self.feature_shape:
            f = images.to(cast(nn.Conv2d, self.conv[0]).weight.device)
        else:
            side = self.image_size
            raise ValueError(f"expected uint8 images (B, {3 * self.views}, {side}, {side}) or trunk "
                             f"features (B, {', '.join(map(str, self.feature_shape))}), "
                             f"got {images.dtype} {tuple(images.shape)}")
        b = f.shape[0]
        # late: (B*V, F, h, w), each view on its own; early: (B, V*F, h, w), the views on channels
        f = f.reshape(b * self.views, *f.shape[2:]) if self.late else f.reshape(b, -1, *f.shape[3:])
        g = self.conv(f).reshape(b, -1)    # early (B, 64*h*w); late (B*V, 64, h, w) -> (B, V*64*h*w)
        q = self.head(g)                                             # (B, A*C)
        return q.view(b, self.n_actions, self.n_classes)             # (B, A, C)


def build_qnet(cfg: dict, image_size: int, n_actions: int = NUM_MOVE_ACTIONS) -> QNet:
    """A QNet from model-config keys (arch, width, views, pretrained_path)."""
    return QNet(
        arch=str(cfg["arch"]),
        width=int(cfg["width"]),
        image_size=int(image_size),
        views=int(cfg["views"]),
        n_actions=n_actions,
        fusion=str(cfg["fusion"]),
        pretrained_path=cfg.get("pretrained_path"),
    )
