"""uint8 images as the torch batches networks take: (B, 3, H, W), channels first.

Frames are uint8 arrays H x W x 3 on disk and in the simulator; a network takes a uint8 tensor B x 3 x H x W
and converts it to float on its own device. Here, below every network that reads frames: the COCO Mask
R-CNN of ingestion's people filter (`vlv.data.filters.maskrcnn`) and the networks of `vlv.labels`.
"""

from __future__ import annotations

import numpy as np
import torch


def to_chw(images: torch.Tensor) -> torch.Tensor:
    """(B,H,W,3) or (B,3,H,W) -> (B,3,H,W), without copying when already channel-first."""
    if images.ndim != 4:
        raise ValueError(f"expected a batch of images (B,3,H,W) or (B,H,W,3), got {tuple(images.shape)}")
    if images.shape[1] == 3:
        return images
    if images.shape[-1] == 3:
        return images.permute(0, 3, 1, 2)
    raise ValueError(f"images need 3 colour channels first or last, got shape {tuple(images.shape)}")


def as_batch_tensor(rgb: np.ndarray | torch.Tensor) -> torch.Tensor:
    """uint8 (B,H,W,3) / (B,3,H,W) numpy or torch (a single image is promoted) -> (B,3,H,W) tensor."""
    # np.array copies: memory-mapped frames are read-only
    t = rgb if isinstance(rgb, torch.Tensor) else torch.from_numpy(np.array(rgb))
    if t.ndim == 3:
        t = t.unsqueeze(0)
    if t.dtype != torch.uint8:
        raise ValueError(f"detector input must be uint8 images, got {t.dtype}")
    return to_chw(t)
