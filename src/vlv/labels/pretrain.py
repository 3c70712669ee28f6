"""Trunk pretraining: our stand-in for the paper's ImageNet-pretrained ResNet-18.

The paper initialises its Q-network (and BC) with ImageNet weights; none can be fetched here. Instead the
`pretrain` stage trains the learners' own trunk (`ResNetTrunk(layers=3, width)`, the `small` or `paper`
arch) on semantic segmentation of E_train renders with the simulator's true masks, the same kind of views
our detector learns from (`vlv.labels.detector_data`), and saves the trunk's weights as `trunk.pt`, a state
dict that `model.pretrained_path` (via `vlv.labels.trunk.load_trunk_weights`) loads. It uses no E_test or
E_video image. `pretrain=seg` wires it into every learner built on that trunk (DQN, TD(0), MC, Strong
Supervision, BC); `pretrain=none` (the default) keeps random initialisation.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from vlv.pipeline.inputs import write_atomic

TRUNK_NAME = "trunk.pt"
TRUNK_LAYERS = 3  # the Q-network's trunk: ResNet-18 minus layer4


def trunk_width(model: Mapping[str, Any]) -> int:
    """The trunk width a learner config builds: 64 for `arch: paper`, else `model.width`."""
    return 64 if model.get("arch", "small") == "paper" else int(model.get("width", 16))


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
) -> Path:
    """Render `cfg.images` E_train views with true masks, train trunk + head on them, and write
    `<out_dir>/trunk.pt` (the trunk's state dict, atomically) and `pretrain.json`; returns the trunk path."""
    from vlv.labels.detector import fit_detector, load_detector
    from vlv.labels.detector_data import evaluate_detector, render_detector_set

    out_dir = Path(out_dir)
    images, labels = render_detector_set(
        world_seed, "train", n_houses, int(cfg["images"]), image_size,
        seed=int(cfg.get("seed", 0)), look_at_prob=float(cfg.get("look_at_prob", 0.7)),
        renderer=str(cfg.get("renderer", "tiny")), one_finish=one_finish, n_rooms=n_rooms,
    )
    fit_cfg = {**cfg, "arch": "trunk", "width": int(width), "depth": TRUNK_LAYERS}
    ckpt = fit_detector(images, labels, fit_cfg, out_dir, trainer_cfg, logger)
    det = load_detector(ckpt)
    net = det.module.net
    tmp = out_dir / f".{TRUNK_NAME}.tmp"
    torch.save(net.trunk.state_dict(), tmp)
    os.replace(tmp, out_dir / TRUNK_NAME)
    info = {"width": int(width), "layers": TRUNK_LAYERS, "images": int(len(images)), "houses": int(n_houses),
            "steps": int(cfg.get("steps", 0)), "image_size": int(image_size)}
    n_eval = int(cfg.get("eval_images", 0))
    if n_eval:  # the head's masks on held-out E_test renders: a check that the trunk learned the classes
        info["eval_e_test"] = evaluate_detector(det, world_seed, n_eval, image_size=image_size,
                                                  one_finish=one_finish, n_rooms=n_rooms)
    write_atomic(out_dir / "pretrain.json", json.dumps(info, indent=2))
    ckpt.unlink()  # the trunk is what the learners need; the head is not kept
    return out_dir / TRUNK_NAME
