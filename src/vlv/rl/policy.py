"""Encoders of the end-to-end RL policies, as a stable-baselines3 features extractor.

The paper (End-to-End RL; supplementary S4 item 2) trains Habitat's CNN+recurrent PPO policies with
- RGB through an ImageNet-style ResNet-18 (`rgb_encoder="resnet"`) or Habitat's 3-layer CNN ("3cnn"),
- depth through the 3-layer CNN (there is no standard pretrained depth network),
- the target class as a one-hot vector,
the encodings concatenated and fed to the recurrent cell. The supplementary says the cell is an LSTM;
sb3-contrib's `RecurrentPPO` provides exactly that (`lstm_hidden_size`), so the recurrent part is
RecurrentPPO's LSTM rather than a GRU (see `vlv.rl.bc_init` for what this means for BC init).

`NavEncoder` maps the observation dict SB3 hands a policy (rgb float (B, 3, S, S) in [0, 1] after
SB3's channel transpose and /255, depth float (B, S, S, 1) metres, goal one-hot (B, 5)) to
``ReLU(Linear([rgb_feat, depth_feat, goal]))`` of size `features_dim`. For RGB-only with the ResNet
this is exactly the layout of `vlv.learn.bc.BCNet` (trunk, average pool, concat one-hot, Linear, ReLU),
which is what lets a BC checkpoint initialise it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from vlv.labels.trunk import IMAGENET_MEAN, IMAGENET_STD, ResNetTrunk, load_trunk_weights
from vlv.sim.classes import NUM_CLASSES
from vlv.sim.env import MAX_DEPTH

SENSORS = ("rgbd", "rgb", "depth")
RGB_ENCODERS = ("resnet", "3cnn")
RGB_ARCHS = ("paper", "small")
# Habitat's SimpleCNN: (kernel, stride) of its 3 convolutions, and a compact variant for images
# smaller than it accepts (it needs >= 36 px; the compact one >= 15 px).
HABITAT_CONVS = ((8, 4), (4, 2), (3, 1))
COMPACT_CONVS = ((3, 2), (3, 2), (3, 1))


def _conv_out(size: int, convs: tuple[tuple[int, int], ...]) -> int:
    for k, s in convs:
        size = (size - k) // s + 1
    return size


class SimpleCNN(nn.Module):
    """Habitat's 3-layer CNN: conv 32/64/32 channels, flatten, Linear to `out_dim`, ReLU.

    (B, C, S, S) float -> (B, out_dim). Images under 36 px use 3x3 kernels with strides 2, 2, 1
    (the same depth and channels); under 15 px a ValueError names the size.
    """

    def __init__(self, in_channels: int, image_size: int, out_dim: int = 512) -> None:
        super().__init__()
        convs = HABITAT_CONVS if _conv_out(image_size, HABITAT_CONVS) >= 1 else COMPACT_CONVS
        side = _conv_out(image_size, convs)
        if side < 1:
            raise ValueError(f"SimpleCNN needs images of at least 15 px, got image_size={image_size}")
        chans = (in_channels, 32, 64, 32)
        layers: list[nn.Module] = []
        for i, (k, s) in enumerate(convs):
            layers += [nn.Conv2d(chans[i], chans[i + 1], k, s), nn.ReLU(inplace=True)]
        self.convs = convs
        self.net = nn.Sequential(
            *layers, nn.Flatten(), nn.Linear(32 * side * side, out_dim), nn.ReLU(inplace=True)
        )
        self.out_dim = int(out_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class ResNetEncoder(nn.Module):
    """ResNet-18 stages (`vlv.labels.trunk.ResNetTrunk`, torchvision's BasicBlock and parameter names,
    so a local ImageNet state dict loads) + global average pool: (B, 3, S, S) in [0, 1] -> (B, F).

    `arch="paper"`: ResNet-18's widths (64..512 with `layers=4`); "small": `width` channels first.
    """

    mean: torch.Tensor  # buffers (register_buffer)
    std: torch.Tensor

    def __init__(
        self, arch: str = "paper", width: int = 16, layers: int = 4, pretrained_path: str | None = None
    ) -> None:
        super().__init__()
        if arch not in RGB_ARCHS:
            raise ValueError(f"unknown model.rgb_arch {arch!r}; expected one of {RGB_ARCHS}")
        self.trunk = ResNetTrunk(layers=int(layers), width=64 if arch == "paper" else int(width))
        if pretrained_path:
            load_trunk_weights(self.trunk, pretrained_path)
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        self.out_dim = self.trunk.out_channels

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pool(self.trunk((x - self.mean) / self.std)).flatten(1)


class NavEncoder(BaseFeaturesExtractor):
    """Observation dict -> features (B, features_dim); see the module docstring."""

    def __init__(
        self,
        observation_space: gym.spaces.Dict,
        sensors: str = "rgbd",
        rgb_encoder: str = "resnet",
        rgb_arch: str = "paper",
        rgb_width: int = 16,
        rgb_layers: int = 4,
        cnn_dim: int = 512,
        features_dim: int = 512,
        pretrained_path: str | None = None,
    ) -> None:
        super().__init__(observation_space, int(features_dim))
        if sensors not in SENSORS:
            raise ValueError(f"unknown model.sensors {sensors!r}; expected one of {SENSORS}")
        if rgb_encoder not in RGB_ENCODERS:
            raise ValueError(f"unknown model.rgb_encoder {rgb_encoder!r}; expected one of {RGB_ENCODERS}")
        for key in ("rgb", "depth", "goal"):
            if key not in observation_space.spaces:
                raise ValueError(
                    f"NavEncoder needs observation key {key!r}; got {list(observation_space.spaces)}"
                )
        depth_shape = observation_space["depth"].shape
        if depth_shape is None:
            raise ValueError("NavEncoder needs a depth observation space with a shape")
        size = int(depth_shape[0])
        self.sensors, self.rgb_kind = sensors, rgb_encoder
        self.rgb: nn.Module | None = None
        self.depth: nn.Module | None = None
        width = NUM_CLASSES
        if sensors in ("rgbd", "rgb"):
            if rgb_encoder == "resnet":
                self.rgb = ResNetEncoder(rgb_arch, rgb_width, rgb_layers, pretrained_path)
            else:
                self.rgb = SimpleCNN(3, size, cnn_dim)
            width += self.rgb.out_dim
        if sensors in ("rgbd", "depth"):
            self.depth = SimpleCNN(1, size, cnn_dim)
            width += self.depth.out_dim
        self.fuse = nn.Sequential(nn.Linear(width, int(features_dim)), nn.ReLU(inplace=True))

    def forward(self, obs: Mapping[str, torch.Tensor]) -> torch.Tensor:
        parts = []
        if self.rgb is not None:
            parts.append(self.rgb(obs["rgb"].float()))  # (B, F_rgb)
        if self.depth is not None:
            d = obs["depth"].float()
            if d.shape[-1] == 1:  # (B, S, S, 1)
                d = d.permute(0, 3, 1, 2)
            parts.append(self.depth(d / MAX_DEPTH))  # (B, F_depth)
        goal = obs["goal"].float()
        parts.append(goal.reshape(goal.shape[0], -1))  # (B, 5) one-hot
        return self.fuse(torch.cat(parts, dim=1))


ENCODER_KEYS = (
    "sensors",
    "rgb_encoder",
    "rgb_arch",
    "rgb_width",
    "rgb_layers",
    "cnn_dim",
    "features_dim",
    "pretrained_path",
)


def policy_kwargs(model_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """RecurrentPPO `policy_kwargs` from the model config (`conf/model/ppo.yaml`)."""
    missing = [k for k in (*ENCODER_KEYS, "lstm_hidden") if k not in model_cfg]
    if missing:
        raise ValueError(f"model config lacks keys {missing} (see conf/model/ppo.yaml)")
    enc = {k: model_cfg[k] for k in ENCODER_KEYS}
    for k in ("rgb_width", "rgb_layers", "cnn_dim", "features_dim"):
        enc[k] = int(enc[k])
    return {
        "features_extractor_class": NavEncoder,
        "features_extractor_kwargs": enc,
        "lstm_hidden_size": int(model_cfg["lstm_hidden"]),
        "n_lstm_layers": 1,
        "net_arch": {"pi": [], "vf": []},  # Habitat: linear action and value heads on the recurrent state
        "normalize_images": True,
    }
