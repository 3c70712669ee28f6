"""Detector training and evaluation sets rendered from the simulator, and `evaluate_detector`.

Views are taken from random navigable poses; with probability `look_at_prob` the pose is instead chosen
0.6-4 m from an instance of a random target class and turned towards it (with noise), so that every
class is seen often enough. Labels are the simulator's true masks mapped to 0 (other) / 1..5 (targets).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torchmetrics.functional.classification import binary_average_precision
from tqdm.auto import tqdm

from vlv.labels.segnet import NUM_SEG_CLASSES
from vlv.sim.agent import Pose
from vlv.sim.classes import NUM_CLASSES, ROOM_TYPES, SEG_TARGET_OFFSET, TARGET_CLASSES
from vlv.sim.house import House
from vlv.sim.room_maps import NONE, room_type_map
from vlv.sim.splits import make_split
from vlv.sim.world import MIN_VISIBLE_PIXELS, World

LOOK_RANGE = (0.6, 4.0)  # metres from the looked-at object's centre
YAW_NOISE = 0.3          # radians (std) around the direction to the object


# room-type labels follow the target classes (0 other, 1..5 targets): 6 + the ROOM_TYPES index
ROOM_LABEL_OFFSET = NUM_SEG_CLASSES
NUM_ROOM_SEG_CLASSES = NUM_SEG_CLASSES + len(ROOM_TYPES)


def seg_to_labels(seg: np.ndarray) -> np.ndarray:
    """Simulator segmentation ids -> detector labels uint8: 1..5 for the targets, 0 for everything else."""
    seg = np.asarray(seg)
    lab = seg.astype(np.int64) - SEG_TARGET_OFFSET + 1
    return np.where((lab >= 1) & (lab <= NUM_CLASSES), lab, 0).astype(np.uint8)


def sample_view_pose(world: World, rng: np.random.Generator, look_at_prob: float) -> Pose:
    """A navigable pose, biased (with probability `look_at_prob`) to face a target instance; the class
    is drawn uniformly among those the house has, so small and rare classes are seen often enough."""
    by_class = [world.house.instances(c) for c in TARGET_CLASSES]
    present = [insts for insts in by_class if insts]
    if present and rng.random() < look_at_prob:  # a class first (uniformly), then one of its instances
        insts = present[int(rng.integers(len(present)))]
        obj = insts[int(rng.integers(len(insts)))]
        cx, cy = obj.footprint[0], obj.footprint[1]
        for _ in range(60):
            x, y = world.grid.sample_navigable(rng)
            if LOOK_RANGE[0] <= math.hypot(cx - x, cy - y) <= LOOK_RANGE[1]:
                yaw = math.atan2(cy - y, cx - x) + rng.normal(0.0, YAW_NOISE)
                return Pose(x, y, yaw)
    x, y = world.grid.sample_navigable(rng)
    return Pose(x, y, float(rng.uniform(-math.pi, math.pi)))


def render_views(
    houses: Sequence[House],
    n_images: int,
    image_size: int,
    seed: int = 0,
    look_at_prob: float = 0.7,
    renderer: str = "tiny",
    progress: bool = True,
    room_types: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Render `n_images` views spread evenly over `houses`: rgb uint8 (N,H,W,3), labels uint8 (N,H,W).

    `room_types`: pixels of no target class are labelled with the type of the room their surface is in
    instead of 0, as `ROOM_LABEL_OFFSET + ROOM_TYPES index` (0 stays for pixels that see no room): the
    labels of trunk pretraining that also teaches room types."""
    if not houses:
        raise ValueError("render_views needs at least one house")
    if n_images < 1:
        raise ValueError(f"n_images must be >= 1, got {n_images}")
    rng = np.random.default_rng(seed)
    per_house = np.full(len(houses), n_images // len(houses))
    per_house[: n_images % len(houses)] += 1
    rgb = np.zeros((n_images, image_size, image_size, 3), np.uint8)
    lab = np.zeros((n_images, image_size, image_size), np.uint8)
    bar = tqdm(total=n_images, desc="render detector views", disable=not progress, leave=False)
    i = 0
    for house, n in zip(houses, per_house, strict=True):
        if n == 0:
            continue
        with World(house, img_size=image_size, renderer=renderer) as world:
            for _ in range(int(n)):
                pose = sample_view_pose(world, rng, look_at_prob)
                frame = world.observe(pose)
                rgb[i], lab[i] = frame.rgb[..., :3], seg_to_labels(frame.seg)
                if room_types:
                    rooms = room_type_map(house, frame.depth, pose.x, pose.y, pose.yaw)
                    lab[i] = np.where((lab[i] == 0) & (rooms != NONE), ROOM_LABEL_OFFSET + rooms, lab[i])
                i += 1
                bar.update(1)
    bar.close()
    return rgb, lab


def render_detector_set(
    world_seed: int,
    split: str,
    n_houses: int | None,
    n_images: int,
    image_size: int,
    seed: int = 0,
    look_at_prob: float = 0.7,
    renderer: str = "tiny",
    progress: bool = True,
    one_finish: float = 0.0,
    style: str = "v1",
    n_rooms: tuple[int, int] = (5, 12),
    room_types: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """`render_views` over the first `n_houses` (all when None) houses of `split` ("external", "train",
    "test") of `world_seed` (`n_rooms` and `one_finish` as in `vlv.sim.generate.generate_house`)."""
    houses = make_split(world_seed, split, n_houses, tuple(n_rooms), one_finish=one_finish, style=style)
    return render_views(houses, n_images, image_size, seed, look_at_prob, renderer, progress, room_types)


def present_classes(labels: np.ndarray, min_pixels: float = MIN_VISIBLE_PIXELS) -> np.ndarray:
    """bool (N, 5): class c covers at least `min_pixels` (a fraction if < 1) of each label image."""
    n, h, w = labels.shape
    need = max(1, round(min_pixels * h * w)) if min_pixels < 1 else int(min_pixels)
    counts = np.stack([(labels == c + 1).reshape(n, -1).sum(1) for c in range(NUM_CLASSES)], 1)
    return counts >= need


def score_detector(detector: Any, rgb: np.ndarray, labels: np.ndarray,
                   score_threshold: float = 0.5) -> dict[str, Any]:
    """Per class image-level AP, precision/recall at `score_threshold` and pixel IoU of the instance masks."""
    det = detector.detect(rgb)
    present = present_classes(labels)
    per_class: dict[str, dict[str, float | int | None]] = {}
    for c, cls in enumerate(TARGET_CLASSES):
        s, t = det.scores[:, c], present[:, c]
        ap = (float(binary_average_precision(torch.from_numpy(s), torch.from_numpy(t.astype(np.int64))))
              if t.any() else None)
        pred = s >= score_threshold
        tp = int((pred & t).sum())
        pix_pred = np.zeros(labels.shape, bool)
        for b, insts in enumerate(det.masks):
            for k, _score, mask in insts:
                if k == c:
                    pix_pred[b] |= mask
        pix_true = labels == c + 1
        union = int((pix_pred | pix_true).sum())
        per_class[cls] = {
            "ap": ap,
            "precision": tp / max(int(pred.sum()), 1),
            "recall": tp / max(int(t.sum()), 1) if t.any() else None,
            "iou": int((pix_pred & pix_true).sum()) / union if union else None,
            "positives": int(t.sum()),
        }
    aps = [v["ap"] for v in per_class.values() if v["ap"] is not None]
    ious = [v["iou"] for v in per_class.values() if v["iou"] is not None]
    return {
        "n_images": len(rgb),
        "per_class": per_class,
        "mAP": float(np.mean(aps)) if aps else None,
        "mIoU": float(np.mean(ious)) if ious else None,
        "score_threshold": score_threshold,
    }


def evaluate_detector(
    detector: Any,
    world_seed: int,
    n_images: int,
    n_houses: int | None = None,
    image_size: int = 64,
    seed: int = 12345,
    look_at_prob: float = 0.7,
    renderer: str = "tiny",
    one_finish: float = 0.0,
    style: str = "v1",
    n_rooms: tuple[int, int] = (5, 12),
) -> dict[str, Any]:
    """Render `n_images` held-out views of E_test houses and score the detector on them."""
    rgb, lab = render_detector_set(world_seed, "test", n_houses, n_images, image_size, seed,
                                   look_at_prob, renderer, one_finish=one_finish, n_rooms=n_rooms,
                                   style=style)
    out = score_detector(detector, rgb, lab)
    out.update(world_seed=world_seed, split="test", image_size=image_size)
    return out
