"""V_syn: synthetic egocentric tours of E_video houses (supplementary "Generation of V_syn").

Each tour runs between a random pair of navigable points at least `min_geodesic` metres apart,
following greedy shortest-path plans (`vlv.data.sources.tour_planner`), with a random move action executed
with probability `noise_prob` (0.2; 0 for the no-noise ablation) at each step and replanning
after it. At every pose four views are rendered (front, left, back, right relative to the
heading; view 0 = front) and the store keeps meta `action` (T-1,) int8, `random_action`,
`collided`, `pose` (T, 3), `visible` (T, 5) (front view), `dist` (T, 5), `dist_next`
(T, 3, 5) (the distance after each move action from that pose) and `steps_next` (T, 3, 5) (the
robot actions, turns counted, from the pose after each move action to success:
`vlv.sim.optimal.actions_to_success`; the strong-supervision learner's ground truth).
Houses run in parallel worker processes; everything follows from (world_seed, seed).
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
from vlv.data.sources.tour_planner import run_tour
from vlv.data.store import FrameStore, config_hash, write_video_files
from vlv.sim.agent import Pose
from vlv.sim.classes import NUM_CLASSES, NUM_MOVE_ACTIONS
from vlv.sim.grid import NavGrid
from vlv.sim.house import House
from vlv.sim.optimal import actions_to_success
from vlv.sim.world import World

# The meta a tour records; part of the V_syn data key, so a store without today's meta is rebuilt.
META_VERSION = 2

SOURCE = "syn"
VERSION = 1
VIEW_OFFSETS = (0.0, math.pi / 2, math.pi, -math.pi / 2)  # front, left, back, right (CCW positive)
VIEW_NAMES = ("front", "left", "back", "right")


@dataclass(frozen=True)
class _HouseTask:
    root: str
    house: House
    tours: tuple[tuple[int, str], ...]  # (tour index, content hash)
    seed: int
    image_size: int
    renderer: str
    grid_resolution: float
    noise_prob: float
    min_geodesic: float
    max_geodesic: float
    visible_fraction: float


def sample_endpoints(
    grid: NavGrid, rng: np.random.Generator, min_geodesic: float, max_geodesic: float, tries: int = 100
) -> tuple[tuple[float, float], tuple[float, float], float]:
    """A random (start, goal) pair in the largest navigable component with geodesic in range
    (the longest tried pair short of `min_geodesic` when no pair qualifies)."""
    best: tuple[tuple[float, float], tuple[float, float], float] | None = None
    for _ in range(tries):
        a, b = grid.sample_navigable(rng), grid.sample_navigable(rng)
        d = grid.geodesic(a, b)
        if not math.isfinite(d):
            continue
        if min_geodesic <= d <= max_geodesic:
            return a, b, d
        if d <= max_geodesic and (best is None or d > best[2]):
            best = (a, b, d)
    if best is None:
        raise ValueError("could not sample two connected navigable points for a tour")
    return best


def _house_job(task: _HouseTask, emit) -> None:
    s = task.image_size
    with World(task.house, s, task.renderer, task.grid_resolution) as world:
        grid = world.grid
        for k, chash in task.tours:
            rng = np.random.default_rng([task.seed, task.house.seed, k, 2])
            start, goal, d0 = sample_endpoints(grid, rng, task.min_geodesic, task.max_geodesic)
            pose0 = Pose(start[0], start[1], float(rng.uniform(-math.pi, math.pi)))
            poses, actions, randoms, collided = run_tour(
                grid, pose0, goal, rng, task.noise_prob, step=world.step
            )
            t_len = len(poses)
            frames = np.empty((t_len, 4, s, s, 3), np.uint8)
            visible = np.empty((t_len, NUM_CLASSES), bool)
            dist = np.empty((t_len, NUM_CLASSES), np.float32)
            dist_next = np.empty((t_len, NUM_MOVE_ACTIONS, NUM_CLASSES), np.float32)
            steps_next = np.empty((t_len, NUM_MOVE_ACTIONS, NUM_CLASSES), np.float32)
            for t, p in enumerate(poses):
                for v, off in enumerate(VIEW_OFFSETS):
                    f = world.observe(Pose(p.x, p.y, p.yaw + off))
                    frames[t, v] = f.rgb
                    if v == 0:
                        visible[t] = world.visible(f, task.visible_fraction)
                dist[t] = [grid.distance_to_class(p.x, p.y, c) for c in range(NUM_CLASSES)]
                for a in range(NUM_MOVE_ACTIONS):
                    q, _ = world.step(p, a)
                    dist_next[t, a] = [grid.distance_to_class(q.x, q.y, c) for c in range(NUM_CLASSES)]
                    steps_next[t, a] = [actions_to_success(grid, q.x, q.y, q.yaw, c)
                                        for c in range(NUM_CLASSES)]
            meta = {
                "action": np.asarray(actions, np.int8),
                "random_action": np.asarray(randoms, bool),
                "collided": np.asarray(collided, bool),
                "pose": np.asarray(poses, np.float32),
                "visible": visible,
                "dist": dist,
                "dist_next": dist_next,
                "steps_next": steps_next,
            }
            end_d = grid.geodesic(poses[-1][:2], goal)
            info = {
                "house": task.house.seed,
                "tour": k,
                "start": list(start),
                "goal": list(goal),
                "geodesic": d0,
                "steps": len(actions),
                "random_actions": int(sum(randoms)),
                "reached": bool(end_d <= 0.5),
            }
            emit(
                write_video_files(
                    task.root,
                    f"h{task.house.seed}_t{k:04d}",
                    frames,
                    meta,
                    info,
                    views=4,
                    image_size=s,
                    content_hash=chash,
                )
            )


def generate_syn(
    out_dir: str | os.PathLike[str],
    world_seed: int,
    n_houses: int,
    tours_per_house: int,
    image_size: int,
    seed: int = 0,
    *,
    noise_prob: float = 0.2,
    min_geodesic: float = 2.0,
    max_geodesic: float = 8.0,
    visible_fraction: float = 0.002,
    workers: int = 2,
    renderer: str = "tiny",
    grid_resolution: float = 0.05,
    split: str = "video",
    houses: Sequence[House] | None = None,
    n_rooms: tuple[int, int] = (5, 12),
    one_finish: float = 0.0,
    style: str = "v1",
) -> FrameStore:
    """Render V_syn (see module doc) into a 4-view frame store at `out_dir` and return it.

    `houses` overrides the split (e.g. hand-made test houses).
    """
    if not 0.0 <= noise_prob <= 1.0:
        raise ValueError(f"noise_prob must be in [0, 1], got {noise_prob}")
    if tours_per_house < 1:
        raise ValueError(f"tours_per_house must be at least 1, got {tours_per_house}")
    if not 0 <= min_geodesic <= max_geodesic:
        raise ValueError(f"need 0 <= min_geodesic <= max_geodesic, got {min_geodesic}, {max_geodesic}")
    houses = source_houses("syn", houses, world_seed, split, n_houses, n_rooms, one_finish, style)
    params: dict[str, Any] = {
        "source": SOURCE,
        "version": VERSION,
        "world_seed": world_seed,
        "seed": seed,
        "image_size": image_size,
        "noise_prob": noise_prob,
        "renderer": renderer,
        "min_geodesic": min_geodesic,
        "max_geodesic": max_geodesic,
        "visible_fraction": visible_fraction,
        "grid_resolution": grid_resolution,
        "split": split,
    }
    params.update(house_params(n_rooms, one_finish, style))   # only options that differ from the defaults
    store = FrameStore.create(
        out_dir,
        source=SOURCE,
        image_size=image_size,
        views=4,
        info={"params": params, "views": list(VIEW_NAMES), "houses": [h.seed for h in houses]},
    )
    tasks = []
    for house in houses:
        todo = []
        for k in range(tours_per_house):
            chash = config_hash({**params, "house": house.seed, "tour": k})
            if not store.has(f"h{house.seed}_t{k:04d}", chash, verify=True):
                todo.append((k, chash))
        if todo:
            tasks.append(
                _HouseTask(
                    str(Path(out_dir)),
                    house,
                    tuple(todo),
                    seed,
                    image_size,
                    renderer,
                    grid_resolution,
                    noise_prob,
                    min_geodesic,
                    max_geodesic,
                    visible_fraction,
                )
            )
    run_jobs(
        store,
        _house_job,
        tasks,
        total=sum(len(t.tours) for t in tasks),
        workers=workers,
        desc="V_syn tours",
        unit="tour",
    )
    store.sort_videos()
    return store
