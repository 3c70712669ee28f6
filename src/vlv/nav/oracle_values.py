"""Ground-truth components from the simulator: the perfect value function and true detections.

`OracleValueFunction` gives each view gamma^steps, where steps is the number of robot actions
from the pose the image was taken from to success: forward steps for the geodesic distance beyond
the success radius plus the turns needed to face the first leg of the shortest path. It needs the
poses (`needs_poses`) and the world (`bind`). `TrueDetector` reads the simulator's segmentation
(`needs_seg`): one detection per connected component of each target class, its score the
component's pixel fraction mapped to [0, 1] (`full_fraction` of the image gives 1).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import cv2
import numpy as np
import torch

from vlv.sim.classes import NUM_CLASSES, SEG_TARGET_OFFSET
from vlv.sim.optimal import actions_to_success


class Detections(NamedTuple):
    """Detector output: scores (B, 5) in [0, 1] and, per image, a list of (class, score, bool mask)."""

    scores: np.ndarray
    masks: list[list[tuple[int, float, np.ndarray]]]


class OracleValueFunction:
    """The perfect value function: gamma ** (actions to success) from the grid's class distance."""

    needs_poses = True

    def __init__(self, gamma: float = 0.95, views: int = 1, probe_radius: float = 0.5) -> None:
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"OracleValueFunction: gamma must lie in (0, 1], got {gamma!r}")
        self.gamma = gamma
        self.views = views
        self.probe_radius = probe_radius
        self.world: Any = None

    def bind(self, world: Any) -> None:
        """Use this world's navigable grid for the distances."""
        self.world = world

    def steps_to_goal(self, x: float, y: float, yaw: float, c: int) -> float:
        """Forward steps beyond the success radius plus the turns to face the shortest path."""
        if self.world is None:
            raise RuntimeError("OracleValueFunction needs bind(world) before values()")
        return actions_to_success(self.world.grid, x, y, yaw, c, self.probe_radius)

    def values(
        self, images: torch.Tensor, classes: torch.Tensor, poses: np.ndarray | None = None
    ) -> torch.Tensor:
        """(B,) values for images taken at `poses` (B, 3) = (x, y, yaw); the images themselves are unused."""
        if poses is None:
            raise ValueError("OracleValueFunction.values needs poses=(B, 3) array of (x, y, yaw)")
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        cls = torch.as_tensor(classes).long().view(-1).tolist()
        if len(cls) != len(poses) or images.shape[0] != len(poses):
            raise ValueError(
                f"values: {images.shape[0]} images, {len(cls)} classes, {len(poses)} poses differ"
            )
        out = [
            self.gamma ** self.steps_to_goal(float(x), float(y), float(t), int(c))
            for (x, y, t), c in zip(poses, cls, strict=True)
        ]
        return torch.tensor(out, dtype=torch.float32)


class TrueDetector:
    """A detector that reads the true segmentation (the true-detections ablation and the tests)."""

    needs_seg = True

    def __init__(self, full_fraction: float = 0.04, min_pixels: int = 4) -> None:
        if not 0.0 < full_fraction <= 1.0:
            raise ValueError(f"TrueDetector: full_fraction must lie in (0, 1], got {full_fraction!r}")
        self.full_fraction = full_fraction
        self.min_pixels = min_pixels

    def detect(self, rgb: np.ndarray, seg: np.ndarray | None = None) -> Detections:
        """Detections for a batch: rgb (B, H, W, 3) (unused) and seg (B, H, W) int ids."""
        if seg is None:
            raise ValueError("TrueDetector.detect needs seg=(B, H, W) segmentation from the simulator")
        seg = np.asarray(seg)
        if seg.ndim == 2:
            seg = seg[None]
        b, h, w = seg.shape
        scores = np.zeros((b, NUM_CLASSES), dtype=np.float32)
        masks: list[list[tuple[int, float, np.ndarray]]] = []
        for k in range(b):
            dets = []
            for c in range(NUM_CLASSES):
                m = (seg[k] == SEG_TARGET_OFFSET + c).astype(np.uint8)
                if int(m.sum()) < self.min_pixels:
                    continue
                n, labels = cv2.connectedComponents(m, connectivity=8)
                for lab in range(1, n):
                    inst = labels == lab
                    px = int(inst.sum())
                    if px < self.min_pixels:
                        continue
                    score = float(min(px / (h * w) / self.full_fraction, 1.0))
                    dets.append((c, score, inst))
                    scores[k, c] = max(scores[k, c], score)
            masks.append(dets)
        return Detections(scores, masks)

    def scores(self, rgb: np.ndarray, seg: np.ndarray | None = None) -> np.ndarray:
        return self.detect(rgb, seg).scores
