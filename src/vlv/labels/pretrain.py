"""Trunk pretraining: our stand-in for the paper's ImageNet-pretrained ResNet-18.

The paper initialises its Q-network, BC and the RL rows' RGB ResNet with ImageNet weights; none can be
fetched here. Instead the `pretrain` stage trains the learners' own trunk (`ResNetTrunk(layers, width)`:
3 stages for the Q-network and BC, the RL encoder's `rgb_layers` for RL) on semantic segmentation of
E_external renders with the simulator's true masks, houses no experiment navigates, films or evaluates in
(`vlv.sim.splits`), and saves the trunk's weights as `trunk.pt`, a state dict that `model.pretrained_path`
(via `vlv.labels.trunk.load_trunk_weights`) loads. `pretrain=seg` (the default) wires it into every learner
built on that trunk; `pretrain=none` keeps random initialisation.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

import torch

from vlv.fileio import write_atomic
from vlv.labels.detector import fit_detector, load_detector
from vlv.labels.detector_data import (
    NUM_ROOM_SEG_CLASSES,
    ROOM_LABEL_OFFSET,
    evaluate_detector,
    render_detector_set,
)
from vlv.labels.segnet import NUM_SEG_CLASSES, TrunkSegNet

TRUNK_NAME = "trunk.pt"
TRUNK_LAYERS = 3  # the Q-network's trunk: ResNet-18 minus layer4


def trunk_width(model: Mapping[str, Any]) -> int:
    """The trunk width a learner config builds: 64 for `arch: paper`, else `model.width` (the RL encoder's
    `rgb_arch` and `rgb_width` for `model=ppo`)."""
    if model.get("name") == "ppo":
        return 64 if model.get("rgb_arch") == "paper" else int(model["rgb_width"])
    return 64 if model["arch"] == "paper" else int(model["width"])


def trunk_layers(model: Mapping[str, Any]) -> int:
    """The ResNet stages a learner config builds: the RL encoder's `rgb_layers`, else TRUNK_LAYERS."""
    return int(model["rgb_layers"]) if model.get("name") == "ppo" else TRUNK_LAYERS


def takes_trunk(model: Mapping[str, Any]) -> bool:
    """Whether a learner config has a ResNet trunk that starts from the pretrain stage: every value learner
    and BC; an RL row only with an RGB ResNet encoder and no BC initialisation (BC + RL's trunk comes
    through its BC policy)."""
    if model.get("name") == "none":
        return False
    if model.get("name") == "ppo":
        return (model.get("sensors") in ("rgb", "rgbd") and model.get("rgb_encoder") == "resnet"
                and model.get("init") != "bc")
    return True


def room_type_accuracy(det: Any, world_seed: int, n_images: int, image_size: int, one_finish: float,
                       n_rooms: tuple[int, int], style: str = "v1") -> float:
    """The fraction of E_test pixels that see a room (and no target) whose most likely room type, among
    the head's room-type channels, is the true one (chance: about 1/8)."""
    images, labels = render_detector_set(world_seed, "test", None, n_images, image_size, seed=1,
                                         one_finish=one_finish, n_rooms=n_rooms, room_types=True,
                                         progress=False, style=style)
    probs = det.probs(images)                                          # (N, 6 + R, H, W)
    pred = probs[:, ROOM_LABEL_OFFSET:].argmax(1).numpy() + ROOM_LABEL_OFFSET
    mask = labels >= ROOM_LABEL_OFFSET
    return float((pred[mask] == labels[mask]).mean()) if mask.any() else 0.0


def pretrain_trunk(
    world_seed: int,
    n_houses: int,
    image_size: int,
    width: int,
    cfg: Mapping[str, Any],
    out_dir: str | Path,
    trainer_cfg: Mapping[str, Any] | None = None,
    logger: Any = None,
    one_finish: float = 0.0,
    n_rooms: tuple[int, int] = (5, 12),
    layers: int = TRUNK_LAYERS,
    style: str = "v1",
) -> Path:
    """Render `cfg.images` views of `cfg.split` (E_external) with true masks, train trunk (`layers` ResNet
    stages) + head on them, and write `<out_dir>/trunk.pt` (the trunk's state dict, atomically) and
    `pretrain.json`; returns the trunk path."""
    out_dir = Path(out_dir)
    rooms = bool(cfg["room_types"])   # also label every other pixel with its room's type
    images, labels = render_detector_set(
        world_seed, str(cfg["split"]), n_houses, int(cfg["images"]), image_size,
        seed=int(cfg["seed"]), look_at_prob=float(cfg["look_at_prob"]),
        renderer=str(cfg["renderer"]), one_finish=one_finish, n_rooms=n_rooms, room_types=rooms,
        style=style,
    )
    fit_cfg = {**cfg, "arch": "trunk", "width": int(width), "depth": int(layers),
               "num_classes": NUM_ROOM_SEG_CLASSES if rooms else NUM_SEG_CLASSES}
    ckpt = fit_detector(images, labels, fit_cfg, out_dir, trainer_cfg, logger)
    det = load_detector(ckpt)
    net = cast(TrunkSegNet, det.module.net)  # arch="trunk"
    tmp = out_dir / f".{TRUNK_NAME}.tmp"
    torch.save(net.trunk.state_dict(), tmp)
    os.replace(tmp, out_dir / TRUNK_NAME)
    info = {"width": int(width), "layers": int(layers), "split": str(cfg["split"]),
            "images": int(len(images)), "houses": int(n_houses),
            "steps": int(cfg["steps"]), "image_size": int(image_size)}
    n_eval = int(cfg["eval_images"])
    if n_eval:  # the head's masks on held-out E_test renders: a check that the trunk learned the classes
        info["eval_e_test"] = evaluate_detector(det, world_seed, n_eval, image_size=image_size,
                                                  one_finish=one_finish, n_rooms=n_rooms, style=style)
        if rooms:
            info["room_type_accuracy_e_test"] = room_type_accuracy(det, world_seed, n_eval, image_size,
                                                                   one_finish, n_rooms, style)
    write_atomic(out_dir / "pretrain.json", json.dumps(info, indent=2))
    ckpt.unlink()  # the trunk is what the learners need; the head is not kept
    return out_dir / TRUNK_NAME
