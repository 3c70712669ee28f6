"""Interaction data in E_train: a robot executing random actions (paper, "Action Grounding").

`generate_interaction(out_dir, world_seed, n_houses, n_frames, image_size, seed)` splits `n_frames`
over the first `n_houses` train houses; in each house it runs episodes of random length (uniform
in `episode_len`) from random navigable poses, choosing forward / left / right with
probabilities `action_probs`, and stores each episode as one video (views = 1) with meta
`action` (T-1,) int8, `collided` (T-1,) bool, `pose` (T, 3), `depth` (T, H, W) float16,
`visible` (T, 5) and `dist` (T, 5). Everything follows from (world_seed, seed); finished
episodes are skipped on resume (their content hash covers every setting that shapes them).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vlv.data.parallel import house_params, run_jobs, source_houses
from vlv.data.store import FrameStore, VideoInfo, config_hash, write_video_files
from vlv.sim.agent import Pose
from vlv.sim.classes import NUM_CLASSES, NUM_MOVE_ACTIONS
from vlv.sim.house import House
from vlv.sim.world import World

SOURCE = "interaction"
VERSION = 1


@dataclass(frozen=True)
class _HouseTask:
    root: str
    house: House
    episodes: tuple[tuple[int, int, str], ...]  # (episode index, length in frames, content hash)
    seed: int
    image_size: int
    renderer: str
    grid_resolution: float
    action_probs: tuple[float, ...]


def episode_lengths(n_frames: int, lo: int, hi: int, rng: np.random.Generator) -> list[int]:
    """Random episode lengths (frames, each in [lo, hi]) summing exactly to `n_frames`."""
    if lo < 2 or hi < lo:
        raise ValueError(f"episode_len must satisfy 2 <= min <= max, got [{lo}, {hi}]")
    out, left = [], n_frames
    while left > 0:
        n = int(rng.integers(lo, hi + 1))
        if left - n < lo:  # the rest would make a too-short episode: take it all now
            n = left
        out.append(n)
        left -= n
    return out


def _split_frames(n_frames: int, n_houses: int) -> list[int]:
    base, extra = divmod(n_frames, n_houses)
    return [base + (1 if i < extra else 0) for i in range(n_houses)]


def _house_job(task: _HouseTask, emit) -> None:
    probs = np.asarray(task.action_probs, dtype=np.float64)
    with World(task.house, task.image_size, task.renderer, task.grid_resolution) as world:
        grid = world.grid
        for k, length, chash in task.episodes:
            rng = np.random.default_rng([task.seed, task.house.seed, k, 1])
            x, y = grid.sample_navigable(rng)
            pose = Pose(x, y, float(rng.uniform(-math.pi, math.pi)))
            s = task.image_size
            frames = np.empty((length, 1, s, s, 3), np.uint8)
            depth = np.empty((length, s, s), np.float16)
            poses = np.empty((length, 3), np.float32)
            visible = np.empty((length, NUM_CLASSES), bool)
            dist = np.empty((length, NUM_CLASSES), np.float32)
            actions = rng.choice(NUM_MOVE_ACTIONS, size=length - 1, p=probs).astype(np.int8)
            collided = np.zeros(length - 1, bool)
            for t in range(length):
                f = world.observe(pose)
                frames[t, 0], depth[t] = f.rgb, f.depth
                poses[t] = pose
                visible[t] = world.visible(f)
                dist[t] = [grid.distance_to_class(pose.x, pose.y, c) for c in range(NUM_CLASSES)]
                if t < length - 1:
                    pose, collided[t] = world.step(pose, int(actions[t]))
            meta = {
                "action": actions,
                "collided": collided,
                "pose": poses,
                "depth": depth,
                "visible": visible,
                "dist": dist,
            }
            info = {"house": task.house.seed, "episode": k, "collisions": int(collided.sum())}
            emit(
                write_video_files(
                    task.root,
                    f"h{task.house.seed}_e{k:04d}",
                    frames,
                    meta,
                    info,
                    views=1,
                    image_size=s,
                    content_hash=chash,
                )
            )


def generate_interaction(
    out_dir: str | os.PathLike[str],
    world_seed: int,
    n_houses: int,
    n_frames: int,
    image_size: int,
    seed: int = 0,
    *,
    action_probs: Sequence[float] = (0.6, 0.2, 0.2),
    episode_len: Sequence[int] = (10, 60),
    workers: int = 2,
    renderer: str = "tiny",
    grid_resolution: float = 0.05,
    split: str = "train",
    houses: Sequence[House] | None = None,
    n_rooms: tuple[int, int] = (5, 12),
    one_finish: float = 0.0,
    style: str = "v1",
) -> FrameStore:
    """Random-action interaction frames in the `split` houses (see module doc); returns the store.

    `houses` overrides the split (e.g. hand-made test houses).
    """
    probs = tuple(float(p) for p in action_probs)
    if len(probs) != NUM_MOVE_ACTIONS or min(probs) < 0 or not math.isclose(sum(probs), 1.0, abs_tol=1e-6):
        raise ValueError(
            f"action_probs must be {NUM_MOVE_ACTIONS} non-negative numbers summing to 1, "
            f"got {list(action_probs)}"
        )
    if n_frames < 2:
        raise ValueError(f"n_frames must be at least 2, got {n_frames}")
    lo, hi = (int(v) for v in episode_len)
    houses = source_houses("interaction", houses, world_seed, split, n_houses, n_rooms, one_finish, style)
    params: dict[str, Any] = {
        "source": SOURCE,
        "version": VERSION,
        "world_seed": world_seed,
        "seed": seed,
        "image_size": image_size,
        "action_probs": probs,
        "renderer": renderer,
        "grid_resolution": grid_resolution,
        "split": split,
    }
    params.update(house_params(n_rooms, one_finish, style))   # only options that differ from the defaults
    store = FrameStore.create(
        out_dir,
        source=SOURCE,
        image_size=image_size,
        views=1,
        info={"params": params, "n_frames": n_frames, "houses": [h.seed for h in houses]},
    )
    tasks, todo = [], 0
    for house, nf in zip(houses, _split_frames(n_frames, len(houses)), strict=True):
        lengths = episode_lengths(nf, lo, hi, np.random.default_rng([seed, house.seed, 0])) if nf >= 2 else []
        eps = []
        for k, n in enumerate(lengths):
            chash = config_hash({**params, "house": house.seed, "episode": k, "length": n})
            if not store.has(f"h{house.seed}_e{k:04d}", chash, verify=True):
                eps.append((k, n, chash))
                todo += n
        if eps:
            tasks.append(
                _HouseTask(
                    str(Path(out_dir)), house, tuple(eps), seed, image_size, renderer, grid_resolution, probs
                )
            )

    def frames_of(v: VideoInfo) -> int:
        return v.length

    run_jobs(
        store,
        _house_job,
        tasks,
        total=todo,
        workers=workers,
        desc="interaction",
        unit="frame",
        count=frames_of,
    )
    store.sort_videos()
    return store
