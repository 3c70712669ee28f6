"""Shared, session-cached builders for the vlv.labels tests: rendered stores and a trained psi.

Everything is real: interaction frames are rendered with the simulator in the hand-made two-room house
(`vlv.sim.fixtures`) by the data stage's generator; nothing is mocked.
"""

from __future__ import annotations

import functools
import tempfile
from pathlib import Path

import numpy as np
import torch

from vlv.data.interaction import generate_interaction
from vlv.data.store import FrameStore
from vlv.sim.fixtures import two_room_house

SIZE = 32            # image size of the test stores
TRAINER = {"accelerator": "cpu", "devices": 1, "enable_progress_bar": False, "log_every_n_steps": 5}
INVERSE_CFG = {"trunk_layers": 2, "width": 16, "conv_channels": 32, "fc_hidden": 64, "pool": 2, "lr": 2e-3,
               "steps": 120, "batch": 32, "val_fraction": 0.25, "val_every_n_epochs": 1000, "seed": 0}

torch.set_num_threads(2)


@functools.cache
def _tmp() -> Path:
    return Path(tempfile.mkdtemp(prefix="vlv_labels_tests_"))


@functools.cache
def interaction_store(name: str = "interaction", n_frames: int = 480, seed: int = 0) -> FrameStore:
    """Random-action interaction frames in the two-room house (true actions, visible, dist)."""
    return generate_interaction(_tmp() / name, world_seed=0, n_houses=1, n_frames=n_frames, image_size=SIZE,
                                seed=seed, action_probs=(1 / 3, 1 / 3, 1 / 3), episode_len=(30, 50),
                                workers=1, houses=[two_room_house()])


@functools.cache
def yt_like_store() -> FrameStore:
    """The frames of a small interaction store without any ground truth (as real videos are)."""
    src = interaction_store("syn", n_frames=120, seed=7)
    st = FrameStore.create(_tmp() / "yt", source="yt", image_size=SIZE, views=1)
    for v in src.videos:
        st.write_video(v.name, np.asarray(src.frames(v.name)), meta={})
    return st


@functools.cache
def trained_inverse() -> Path:
    """psi trained on `interaction_store()` (cached for the whole test session)."""
    from vlv.labels.inverse import train_inverse

    return train_inverse(interaction_store(), INVERSE_CFG, TRAINER, _tmp() / "inverse")


def test_interaction_store_has_ground_truth() -> None:
    st = interaction_store()
    assert st.total_frames == 480 and st.views == 1 and st.image_size == SIZE
    meta = st.meta(st.videos[0].name)
    assert {"action", "visible", "dist"} <= set(meta)
    st_yt = yt_like_store()
    assert st_yt.meta(st_yt.videos[0].name) == {}
