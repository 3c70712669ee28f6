"""Shared, session-cached builders for the vlv.labels tests: rendered stores and a trained psi.

Everything is real: interaction frames are rendered with the simulator in the hand-made two-room house
(`vlv.sim.fixtures`) by the data stage's generator; nothing is mocked.
"""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from pathlib import Path

import numpy as np

from vlv.data.sources.interaction import generate_interaction
from vlv.data.store import FrameStore
from vlv.sim.fixtures import two_room_house

SIZE = 32            # image size of the test stores
TRAINER = {"accelerator": "cpu", "devices": 1, "enable_progress_bar": False, "log_every_n_steps": 5}
INVERSE_CFG = {"trunk_layers": 2, "width": 16, "conv_channels": 32, "fc_hidden": 64, "pool": 2, "lr": 2e-3,
               "steps": 150, "batch": 16, "val_fraction": 0.25, "val_every_n_epochs": 1000, "seed": 0,
               "view": 0, "num_workers": 0}
DETECTOR_CFG = {"arch": "unet", "width": 8, "depth": 3, "lr": 5e-3, "steps": 60, "batch": 16, "seed": 0,
                "class_weight_power": 1.0, "class_weight_cap": 20.0,
                "score_topk": 0.01, "mask_threshold": 0.5, "min_area": 0.005}



@functools.cache
def _tmp() -> Path:
    path = Path(tempfile.mkdtemp(prefix="vlv_labels_tests_"))
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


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


@functools.cache
def detector_views(n_images: int = 96, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Views of the two-room house biased to look at its objects: rgb (N,H,W,3), labels (N,H,W)."""
    from vlv.labels.detector_data import render_views

    return render_views([two_room_house()], n_images, SIZE, seed=seed, progress=False)


@functools.cache
def trained_detector() -> Path:
    """Our detector trained on `detector_views()` (cached for the whole test session)."""
    from vlv.labels.detector import fit_detector

    rgb, lab = detector_views()
    return fit_detector(rgb, lab, DETECTOR_CFG, _tmp() / "detector", TRAINER)


def test_interaction_store_has_ground_truth() -> None:
    st = interaction_store()
    assert st.total_frames == 480 and st.views == 1 and st.image_size == SIZE
    meta = st.meta(st.videos[0].name)
    assert {"action", "visible", "dist"} <= set(meta)
    st_yt = yt_like_store()
    assert st_yt.meta(st_yt.videos[0].name) == {}
