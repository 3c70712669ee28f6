"""ObjectGoal navigation as a gymnasium environment (id ``vlv/ObjectNav-v0``).

Observation: Dict(rgb uint8 (S, S, 3), depth float32 (S, S, 1) metres clipped to [0, 10],
goal Discrete(5)); action: Discrete(4) = FORWARD, LEFT, RIGHT, STOP (`vlv.sim.classes`).

An episode ends (terminated) on STOP, a success when the agent is within 1.0 m geodesic of the
target class (`NavGrid.reached`); with `allow_stop=False` (the paper's oracle stop) STOP is a
no-op and the episode ends as soon as the agent is within that distance. It is truncated after
`max_steps` steps. Rewards: "sparse" gives `success_reward` on success, else 0; "dense" adds the
geodesic progress (previous - current distance to the class) and `slack` at every step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from vlv.sim.agent import Pose
from vlv.sim.classes import NUM_CLASSES, STOP, SUCCESS_DISTANCE
from vlv.sim.episodes import MAX_START_DISTANCE, Episode, make_episode
from vlv.sim.generate import generate_house
from vlv.sim.house import House
from vlv.sim.scene import RENDERERS
from vlv.sim.splits import split_seeds
from vlv.sim.world import World

MAX_DEPTH = 10.0
REWARDS = ("sparse", "dense")
SPLITS = ("train", "test", "video")


def _generate(seed: int, n_rooms: tuple[int, int], one_finish: float = 0.0) -> House:
    return generate_house(int(seed), tuple(n_rooms), one_finish=one_finish)


def resolve_house_seeds(house_seeds: Sequence[int] | None, split: str | None, world_seed: int,
                        n_houses: int | None) -> list[int]:
    """House seeds given directly, or the first `n_houses` of `split` of `world_seed` (all when None)."""
    if house_seeds is not None:
        seeds = [int(s) for s in house_seeds]
    elif split is not None:
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
        seeds = list(split_seeds(world_seed, split))
        if n_houses is not None:
            if n_houses <= 0:
                raise ValueError(f"n_houses must be > 0, got {n_houses}")
            seeds = seeds[:n_houses]
    else:
        raise ValueError("ObjectNavEnv needs houses, house_seeds, or split (+ world_seed, n_houses)")
    if not seeds:
        raise ValueError("ObjectNavEnv got an empty list of houses")
    return seeds


class ObjectNavEnv(gym.Env):
    """Semantic visual navigation (ObjectGoal) in procedural pybullet houses.

    Houses come from `houses` (House objects), `house_seeds`, or `split` + `world_seed` +
    `n_houses` (generated with `generate_house(seed, n_rooms, one_finish=...)`, as `make_split` does).
    With `episodes` (list[Episode]) resets go through them in order (or `options={"episode": ep}`);
    otherwise each reset samples a house, a target class present in it and a start 1-15 m from it
    with the env's `np_random`. Worlds are built lazily, the last one is kept.
    info: pose, distance_to_goal, collided, success, episode.
    The class needs its houses named; the registered id `gym.make("vlv/ObjectNav-v0")` defaults to
    the 15 E_train houses of world seed 0 (`vlv.sim.ENV_DEFAULTS`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, house_seeds: Sequence[int] | None = None, *, split: str | None = None,
                 world_seed: int = 0, n_houses: int | None = None, houses: Sequence[House] | None = None,
                 img_size: int = 64, max_steps: int = 500, reward: str = "sparse",
                 success_reward: float = 2.5, slack: float = -0.01, allow_stop: bool = True,
                 episodes: Sequence[Episode] | None = None, renderer: str = "tiny",
                 grid_resolution: float = 0.05, n_rooms: tuple[int, int] = (5, 12),
                 render_mode: str | None = None, one_finish: float = 0.0) -> None:
        if not isinstance(img_size, (int, np.integer)) or img_size <= 0:
            raise ValueError(f"img_size must be a positive integer, got {img_size!r}")
        if max_steps <= 0:
            raise ValueError(f"max_steps must be > 0, got {max_steps}")
        if reward not in REWARDS:
            raise ValueError(f"unknown reward {reward!r}; expected one of {REWARDS}")
        if renderer not in RENDERERS:
            raise ValueError(f"unknown renderer {renderer!r}; expected one of {RENDERERS}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; expected 'rgb_array' or None")
        if houses is not None:
            self._houses: dict[int, House] = {}
            for h in houses:
                if h.seed in self._houses:
                    raise ValueError(f"two houses share seed {h.seed}; house seeds must be unique")
                self._houses[h.seed] = h
            self.house_seeds = list(self._houses)
        else:
            self._houses = {}
            self.house_seeds = resolve_house_seeds(house_seeds, split, world_seed, n_houses)
        self.split = split or "custom"
        self.img_size, self.max_steps, self.reward_type = int(img_size), int(max_steps), reward
        self.success_reward, self.slack = float(success_reward), float(slack)
        self.allow_stop = bool(allow_stop)
        self.renderer, self.grid_resolution, self.render_mode = renderer, grid_resolution, render_mode
        self.n_rooms = (int(n_rooms[0]), int(n_rooms[1]))
        self.one_finish = float(one_finish)
        self.episodes = list(episodes) if episodes is not None else None
        self._next_episode = 0
        s = self.img_size
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (s, s, 3), np.uint8),
            "depth": spaces.Box(0.0, MAX_DEPTH, (s, s, 1), np.float32),
            "goal": spaces.Discrete(NUM_CLASSES),
        })
        self.action_space = spaces.Discrete(4)
        self._world: World | None = None
        self._world_seed: int | None = None
        self._starts: dict[int, np.ndarray] = {}
        self._rgb: np.ndarray | None = None
        self.episode: Episode | None = None
        self.pose: Pose | None = None

    # ------------------------------------------------------------------ worlds and episodes
    @property
    def world(self) -> World:
        if self._world is None:
            raise RuntimeError("call reset() before using the environment")
        return self._world

    def _house(self, seed: int) -> House:
        if seed in self._houses:
            return self._houses[seed]
        if self._houses and seed not in self.house_seeds:
            raise ValueError(f"episode house seed {seed} is not among this env's houses {self.house_seeds}")
        return _generate(seed, self.n_rooms, self.one_finish)

    def _use_world(self, seed: int) -> World:
        if self._world_seed != seed or self._world is None:
            if self._world is not None:
                self._world.close()
            self._world = None
            self._world = World(self._house(seed), self.img_size, self.renderer, self.grid_resolution)
            self._world_seed = seed
            self._starts = {}
        return self._world

    def _start_cells(self, c: int) -> np.ndarray:
        """Navigable cells (largest component) 1-15 m from class c in the current world (cached)."""
        if c not in self._starts:
            g = self.world.grid
            field = g.class_distance(c)
            self._starts[c] = np.argwhere(g.largest_component & (field > SUCCESS_DISTANCE)
                                          & (field <= MAX_START_DISTANCE))
        return self._starts[c]

    def _sample_episode(self) -> Episode:
        rng = self.np_random
        for _ in range(4 * len(self.house_seeds)):
            h = int(rng.integers(len(self.house_seeds)))
            self._use_world(self.house_seeds[h])
            classes = [c for c in range(NUM_CLASSES) if len(self._start_cells(c))]
            if not classes:
                continue
            c = classes[int(rng.integers(len(classes)))]
            cells = self._start_cells(c)
            i, j = cells[int(rng.integers(len(cells)))]
            x, y = self.world.grid.cell_to_world(int(i), int(j))
            yaw = float(math.pi - rng.uniform(0.0, 2 * math.pi))
            d = float(self.world.grid.class_distance(c)[i, j])
            return make_episode(self.house_seeds[h], h, self.split, Pose(x, y, yaw), c, d)
        raise RuntimeError(f"no house among {self.house_seeds} has a reachable target class")

    # ------------------------------------------------------------------ gym API
    def _obs(self) -> dict[str, Any]:
        if self.episode is None or self.pose is None:
            raise RuntimeError("call reset() before step()")
        frame = self.world.observe(self.pose)
        self._rgb = frame.rgb
        depth = np.minimum(frame.depth, MAX_DEPTH)[..., None]
        return {"rgb": frame.rgb, "depth": depth, "goal": int(self.episode.target)}

    def _info(self, distance: float, collided: bool, success: bool) -> dict[str, Any]:
        if self.pose is None:
            raise RuntimeError("call reset() before step()")
        return {"pose": tuple(self.pose), "distance_to_goal": float(distance), "collided": bool(collided),
                "success": bool(success), "episode": self.episode}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "episode" in options:
            ep = options["episode"]
        elif self.episodes:
            ep = self.episodes[self._next_episode % len(self.episodes)]
            self._next_episode += 1
        else:
            ep = self._sample_episode()
        if not isinstance(ep, Episode):
            raise ValueError(f"options['episode'] must be an Episode, got {type(ep).__name__}")
        self._use_world(ep.house_seed)
        self.episode, self.pose, self.steps = ep, ep.start, 0
        self._distance = self.world.grid.distance_to_class(ep.start.x, ep.start.y, ep.target)
        return self._obs(), self._info(self._distance, False, False)

    def step(self, action):
        if self.episode is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"invalid action {action!r}; expected an integer in [0, 4)")
        action = int(action)
        ep, grid = self.episode, self.world.grid
        if action == STOP and not self.allow_stop:
            collided = False        # oracle stop: STOP is a no-op
        else:
            self.pose, collided = self.world.step(self.pose, action)
        self.steps += 1
        dist = grid.distance_to_class(self.pose.x, self.pose.y, ep.target)
        reached = dist <= SUCCESS_DISTANCE
        if self.allow_stop:
            terminated = action == STOP
            success = terminated and reached
        else:
            terminated = success = reached
        truncated = not terminated and self.steps >= self.max_steps
        reward = self.success_reward if success else 0.0
        if self.reward_type == "dense":
            progress = self._distance - dist
            reward += (progress if math.isfinite(progress) else 0.0) + self.slack
        self._distance = dist
        info = self._info(dist, collided, success)
        return self._obs(), float(reward), bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        """The last RGB observation (render_mode "rgb_array")."""
        return self._rgb if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._world is not None:
            self._world.close()
            self._world, self._world_seed = None, None
