"""A house's pybullet scene and navigable grid together, with ground-truth helpers."""

from __future__ import annotations

from typing import Any

import numpy as np

from vlv.sim.agent import Pose, step_pose
from vlv.sim.classes import NUM_CLASSES, SEG_TARGET_OFFSET
from vlv.sim.grid import NavGrid
from vlv.sim.house import House
from vlv.sim.scene import Frame, Scene

MIN_VISIBLE_PIXELS = 0.002   # default visibility threshold, as a fraction of the image's pixels


class World:
    """`World(house, img_size=64, renderer="tiny", grid_resolution=0.05)`: `.house`, `.scene`, `.grid`.

    Use as a context manager (or call `close()`) to release the pybullet client.
    """

    def __init__(self, house: House, img_size: int = 64, renderer: str = "tiny",
                 grid_resolution: float = 0.05) -> None:
        self.house = house
        self.grid = NavGrid.from_house(house, resolution=grid_resolution)
        self.scene = Scene(house, img_size, renderer)

    @property
    def img_size(self) -> int:
        return self.scene.img_size

    def observe(self, pose: Pose, **camera: Any) -> Frame:
        """Render the first-person frame at `pose`; `camera`: height/pitch/roll/hfov/size of Scene.render."""
        return self.scene.render(pose.x, pose.y, pose.yaw, **camera)

    def step(self, pose: Pose, action: int) -> tuple[Pose, bool]:
        """Apply one action on this world's grid: (new pose, collided)."""
        return step_pose(self.grid, pose, action)

    @staticmethod
    def visible(frame: Frame, min_pixels: int | float = MIN_VISIBLE_PIXELS) -> np.ndarray:
        """bool (5,): whether each target class covers at least `min_pixels` pixels of the frame.

        An int is a pixel count; a float below 1 is a fraction of the image's pixels.
        """
        seg = np.asarray(frame.seg)
        need = min_pixels * seg.size if isinstance(min_pixels, float) and min_pixels < 1 else min_pixels
        counts = np.bincount(seg.ravel().astype(np.int64), minlength=SEG_TARGET_OFFSET + NUM_CLASSES)
        return counts[SEG_TARGET_OFFSET:SEG_TARGET_OFFSET + NUM_CLASSES] >= max(need, 1)

    def close(self) -> None:
        self.scene.close()

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
