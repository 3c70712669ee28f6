"""Trunk pretraining that also teaches room types (`pretrain.room_types=true`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from vlv.labels.detector_data import NUM_ROOM_SEG_CLASSES, ROOM_LABEL_OFFSET, render_views
from vlv.labels.pretrain import pretrain_trunk
from vlv.learn.nets import QNet
from vlv.sim.classes import ROOM_TYPES
from vlv.sim.fixtures import two_room_house


def test_room_labels_mark_each_rooms_surfaces_and_leave_the_targets():
    house = two_room_house()
    rgb, plain = render_views([house], 24, 32, seed=3, progress=False)
    _, rooms = render_views([house], 24, 32, seed=3, progress=False, room_types=True)
    targets = (plain >= 1) & (plain < ROOM_LABEL_OFFSET)
    assert np.array_equal(rooms[targets], plain[targets])           # the five targets are kept
    seen = set(np.unique(rooms[rooms >= ROOM_LABEL_OFFSET]) - ROOM_LABEL_OFFSET)
    assert seen == {ROOM_TYPES.index("bedroom"), ROOM_TYPES.index("bathroom")}
    assert rooms.max() < NUM_ROOM_SEG_CLASSES
    assert (rooms[~targets] >= ROOM_LABEL_OFFSET).mean() > 0.5       # most other pixels see a room


def test_a_trunk_pretrained_with_room_types_loads_into_a_qnet(tmp_path: Path):
    cfg = {"images": 12, "steps": 3, "batch": 4, "eval_images": 4, "lr": 2e-3, "seed": 0,
           "class_weight_power": 0.5, "class_weight_cap": 5.0, "room_types": True, "split": "external",
           "look_at_prob": 0.7, "renderer": "tiny"}
    path = pretrain_trunk(0, 1, 32, 8, cfg, tmp_path, {"enable_progress_bar": False})
    info = json.loads((tmp_path / "pretrain.json").read_text())
    assert 0.0 <= info["room_type_accuracy_e_test"] <= 1.0
    assert set(info["eval_e_test"]["per_class"]) == {"bed", "chair", "couch", "dining_table", "toilet"}
    net = QNet("small", width=8, image_size=32, pretrained_path=path)
    assert torch.equal(net.trunk.conv1.weight, torch.load(path, weights_only=True)["conv1.weight"])
