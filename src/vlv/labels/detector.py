"""Our object detector D: a semantic-segmentation net trained on E_train renders with true masks.

Per image and class, the detection score is the mean of the `topk` highest class probabilities
(a fraction of the pixels); instance masks are the connected components of the pixels whose
arg-max class is c and whose probability is >= `mask_threshold` (OpenCV), each scored by its mean
probability. At navigation time the masks and the median depth inside them drive the stopping rule
(supplementary S1). `detect`/`scores` are shared with the COCO Mask R-CNN wrapper (`vlv.labels.coco`).
"""

from __future__ import annotations

import os
import pickle
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import lightning.pytorch as pl
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from torch.utils.data import DataLoader, TensorDataset

from vlv.data.tensors import as_batch_tensor
from vlv.labels.detector_data import render_detector_set
from vlv.labels.segnet import NUM_SEG_CLASSES, build_segnet
from vlv.labels.trunk import Normalize
from vlv.sim.classes import NUM_CLASSES

if TYPE_CHECKING:
    from lightning.fabric.utilities.data import AttributeDict

CKPT_NAME = "detector.ckpt"
Instance = tuple[int, float, np.ndarray]  # (class index 0..4, score, bool mask H x W)


@dataclass
class Detections:
    """`scores` float32 (B, 5): per image and class confidence; `masks[b]`: list of instances
    `(class, score, bool mask HxW)`; `person` float32 (B,) where the detector knows people (COCO)."""

    scores: np.ndarray
    masks: list[list[Instance]] = field(default_factory=list)
    person: np.ndarray | None = None


def detection_distances(dets: Detections, depth: np.ndarray, min_score: float = 0.75) -> np.ndarray:
    """Supplementary S1's distance proxy: per image and class, the smallest median depth (metres) inside
    the masks of instances scoring >= `min_score` (tau_c); inf where there is none. depth: (B, H, W)."""
    depth = np.asarray(depth, np.float32)
    if depth.ndim == 2:
        depth = depth[None]
    if len(depth) != len(dets.masks):
        raise ValueError(f"depth has {len(depth)} images, detections {len(dets.masks)}")
    out = np.full((len(depth), NUM_CLASSES), np.inf, np.float32)
    for b, insts in enumerate(dets.masks):
        for c, score, mask in insts:
            if score >= min_score and mask.any():
                if mask.shape != depth[b].shape:
                    raise ValueError(f"mask shape {mask.shape} does not match depth {depth[b].shape}")
                out[b, c] = min(out[b, c], float(np.median(depth[b][mask])))
    return out


def instances_from_probs(probs: np.ndarray, threshold: float, min_area: int) -> list[Instance]:
    """Connected components of each class's confident arg-max region (probs (6,H,W) for one image)."""
    arg = probs.argmax(0)
    out: list[Instance] = []
    for c in range(1, probs.shape[0]):
        binary = ((arg == c) & (probs[c] >= threshold)).astype(np.uint8)
        if binary.sum() < min_area:
            continue
        n, comp, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8)
        for k in range(1, n):
            if stats[k, cv2.CC_STAT_AREA] < min_area:
                continue
            mask = comp == k
            out.append((c - 1, float(probs[c][mask].mean()), mask))
    out.sort(key=lambda inst: -inst[1])
    return out


class DetectorModule(pl.LightningModule):
    """The segmentation net and its training step (weighted per-pixel cross-entropy)."""

    if TYPE_CHECKING:  # save_hyperparameters() fills an AttributeDict (Lightning types any mapping)
        @property
        def hparams(self) -> AttributeDict: ...

    class_weights: torch.Tensor  # a buffer (register_buffer)

    def __init__(
        self,
        arch: str = "unet",
        width: int = 16,
        depth: int = 3,
        stem_stride: int = 2,
        lr: float = 2e-3,
        weight_decay: float = 1e-4,
        class_weights: list[float] | None = None,
        score_topk: float = 0.01,
        mask_threshold: float = 0.5,
        min_area: float = 0.003,
        channels_last: bool = False,
        num_classes: int = NUM_SEG_CLASSES,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        self.normalize = Normalize()
        # num_classes > 6: classes past the targets (room types, for trunk pretraining) that the
        # detector's scores and instances ignore
        self.net = build_segnet(arch, width, depth, stem_stride, num_classes)
        # NHWC weights and activations: oneDNN's faster convolution layout (1.4-1.9x per training step on
        # a 2-core CPU); only the rounding of the sums differs from NCHW
        self.memory_format = torch.channels_last if channels_last else torch.contiguous_format
        w = torch.ones(num_classes) if class_weights is None else torch.tensor(class_weights).float()
        if w.numel() != num_classes:
            raise ValueError(f"class_weights needs {num_classes} values, got {w.numel()}")
        self.register_buffer("class_weights", w)
        self.net.to(memory_format=self.memory_format)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        """uint8 (B,3,H,W) -> logits (B, 6, H, W)."""
        return self.net(self.normalize(rgb).contiguous(memory_format=self.memory_format))

    def training_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int) -> torch.Tensor:
        rgb, lab = batch
        flip = torch.rand(rgb.shape[0], device=rgb.device) < 0.5  # mirror half the batch (classes unchanged)
        rgb = torch.where(flip[:, None, None, None], rgb.flip(-1), rgb)
        lab = torch.where(flip[:, None, None], lab.flip(-1), lab)
        logits = self(rgb)
        loss = F.cross_entropy(logits, lab.long(), weight=self.class_weights)
        acc = (logits.argmax(1) == lab).float().mean()
        self.log_dict({"train/loss": loss, "train/pixel_acc": acc}, prog_bar=True, batch_size=len(rgb))
        return loss

    def configure_optimizers(self) -> torch.optim.Optimizer:
        hp = self.hparams
        return torch.optim.AdamW(self.parameters(), lr=hp.lr, weight_decay=hp.weight_decay)


class Detector(nn.Module):
    """Inference wrapper: `detect(rgb) -> Detections`, `scores(rgb) -> (B, 5)`, `probs(rgb)`."""

    def __init__(self, module: DetectorModule, batch_size: int = 64) -> None:
        super().__init__()
        self.module = module.eval()
        self.batch_size = int(batch_size)
        hp = module.hparams
        self.score_topk, self.mask_threshold, self.min_area = hp.score_topk, hp.mask_threshold, hp.min_area

    @property
    def device(self) -> torch.device:
        return next(self.module.parameters()).device

    @torch.no_grad()
    def probs(self, rgb: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Per pixel class probabilities float (B, 6, H, W), on the detector's device."""
        x = as_batch_tensor(rgb)
        outs = [self.module(x[i : i + self.batch_size].to(self.device)).softmax(1)
                for i in range(0, len(x), self.batch_size)]
        n = int(self.module.hparams.num_classes)
        return torch.cat(outs) if outs else torch.zeros(0, n, *x.shape[-2:])

    def _scores(self, p: torch.Tensor) -> torch.Tensor:
        flat = p[:, 1:NUM_SEG_CLASSES].flatten(2)  # (B, 5, H*W): the targets' channels
        k = max(1, round(self.score_topk * flat.shape[-1]))
        return flat.topk(k, dim=-1).values.mean(-1)

    @torch.no_grad()
    def scores(self, rgb: np.ndarray | torch.Tensor) -> np.ndarray:
        """float32 (B, 5) per image and class confidence."""
        x = as_batch_tensor(rgb)
        bs = self.batch_size
        out = [self._scores(self.probs(x[i : i + bs])).cpu() for i in range(0, len(x), bs)]
        return torch.cat(out).numpy().astype(np.float32) if out else np.zeros((0, NUM_CLASSES), np.float32)

    @torch.no_grad()
    def detect(self, rgb: np.ndarray | torch.Tensor) -> Detections:
        """Scores and instance masks for a batch of uint8 images."""
        x = as_batch_tensor(rgb)
        min_area = max(1, round(self.min_area * x.shape[-1] * x.shape[-2]))
        scores, masks = [], []
        for i in range(0, len(x), self.batch_size):
            p = self.probs(x[i : i + self.batch_size])
            scores.append(self._scores(p).cpu())
            masks += [instances_from_probs(pi[:NUM_SEG_CLASSES], self.mask_threshold, min_area)
                      for pi in p.cpu().numpy()]
        s = torch.cat(scores).numpy().astype(np.float32) if scores else np.zeros((0, NUM_CLASSES), np.float32)
        return Detections(scores=s, masks=masks)


def pixel_class_weights(labels: np.ndarray, power: float = 0.5, cap: float = 5.0,
                        num_classes: int = NUM_SEG_CLASSES) -> list[float]:
    """Class weights ~ (frequency)^-power, normalised so background is 1, capped (absent classes: cap)."""
    counts = np.bincount(labels.reshape(-1), minlength=num_classes).astype(np.float64)
    freq = counts / max(counts.sum(), 1.0)
    w = np.where(freq > 0, (freq[0] / np.maximum(freq, 1e-12)) ** power, cap)
    return [float(v) for v in np.clip(w, 1.0, cap)]


MODEL_KEYS = ("arch", "width", "depth", "stem_stride", "lr", "weight_decay", "score_topk", "mask_threshold",
              "min_area", "channels_last", "num_classes")


def fit_detector(
    images: np.ndarray,
    labels: np.ndarray,
    cfg: Mapping[str, Any],
    out_dir: str | Path,
    trainer_cfg: Mapping[str, Any] | None = None,
    logger: Any = None,
) -> Path:
    """Train the segmentation net on uint8 images (N,H,W,3) and labels uint8 (N,H,W) in 0..5;
    returns `<out_dir>/detector.ckpt` (written atomically)."""
    images, labels = np.asarray(images), np.asarray(labels)
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise ValueError(f"images must be uint8 (N,H,W,3), got {images.dtype} {images.shape}")
    if labels.shape != images.shape[:3]:
        raise ValueError(f"labels shape {labels.shape} does not match images {images.shape[:3]}")
    n_classes = int(cfg.get("num_classes", NUM_SEG_CLASSES))  # more than 6 only for trunk pretraining
    if labels.max(initial=0) >= n_classes:
        raise ValueError(f"labels must be in 0..{n_classes - 1}, got max {labels.max()}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pl.seed_everything(int(cfg["seed"]), verbose=False)
    weights = pixel_class_weights(labels, float(cfg["class_weight_power"]),
                                  float(cfg["class_weight_cap"]), n_classes)
    module = DetectorModule(**{k: cfg[k] for k in MODEL_KEYS if k in cfg}, class_weights=weights)
    ds = TensorDataset(torch.from_numpy(images).permute(0, 3, 1, 2).contiguous(), torch.from_numpy(labels))
    batch = int(cfg["batch"])
    dl = DataLoader(ds, batch_size=batch, shuffle=True, drop_last=len(ds) > batch)
    targs = dict(trainer_cfg or {})
    targs.setdefault("enable_progress_bar", True)
    trainer = pl.Trainer(
        max_steps=int(cfg["steps"]), max_epochs=-1, limit_val_batches=0,
        logger=logger if logger is not None else pl.loggers.CSVLogger(str(out_dir), name="detector_logs"),
        enable_checkpointing=False, enable_model_summary=False, default_root_dir=str(out_dir), **targs,
    )
    trainer.fit(module, dl)
    tmp = out_dir / f".{CKPT_NAME}.tmp"
    trainer.save_checkpoint(str(tmp))
    os.replace(tmp, out_dir / CKPT_NAME)
    return out_dir / CKPT_NAME


def load_detector(path: str | Path, map_location: str | torch.device = "cpu", **overrides: Any) -> Detector:
    """Load `detector.ckpt` (or a directory holding it); `overrides` replace detection hyper-parameters
    (`score_topk`, `mask_threshold`, `min_area`)."""
    path = Path(path)
    if path.is_dir():
        path = path / CKPT_NAME
    if not path.is_file():
        raise FileNotFoundError(f"detector checkpoint not found: {path}")
    bad = set(overrides) - {"score_topk", "mask_threshold", "min_area"}
    if bad:
        raise ValueError(f"unknown detector overrides {sorted(bad)}")
    try:
        module = DetectorModule.load_from_checkpoint(str(path), map_location=map_location, weights_only=True,
                                                    **overrides)
    except (KeyError, RuntimeError, TypeError, EOFError, OSError, pickle.UnpicklingError) as e:
        raise ValueError(f"{path} is not a compatible detector checkpoint: {e}") from e
    return Detector(module)


def train_detector(
    world_seed: int,
    n_houses: int,
    n_images: int,
    image_size: int,
    cfg: Mapping[str, Any],
    out_dir: str | Path,
    trainer_cfg: Mapping[str, Any] | None = None,
    logger: Any = None,
    one_finish: float = 0.0,
    style: str = "v1",
    n_rooms: tuple[int, int] = (5, 12),
) -> Path:
    """Render `n_images` views of the first `n_houses` houses of split `cfg.split` (E_external, the COCO
    stand-in, by default; biased to look at objects) with their true masks and train our detector on them;
    returns the checkpoint path."""
    images, labels = render_detector_set(
        world_seed, str(cfg["split"]), n_houses, n_images, image_size,
        seed=int(cfg["seed"]), look_at_prob=float(cfg["look_at_prob"]),
        renderer=str(cfg["renderer"]), one_finish=one_finish, n_rooms=n_rooms, style=style,
    )
    return fit_detector(images, labels, cfg, out_dir, trainer_cfg, logger)
