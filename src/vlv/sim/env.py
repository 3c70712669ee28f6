"""ObjectGoal navigation as a gymnasium environment (id ``vlv/ObjectNav-v0``).

Observation: Dict(rgb uint8 (S, S, 3), depth float32 (S, S, 1) metres clipped to [0, 10],
goal Discrete(5)); action: Discrete(4) = FORWARD, LEFT, RIGHT, STOP (`vlv.sim.classes`,
`get_action_meanings()` gives their names in order).

An episode ends (terminated) on STOP, a success when the agent is within 1.0 m geodesic of the
target class (`NavGrid.reached`); with `allow_stop=False` (the paper's oracle stop) STOP is a
no-op and the episode ends as soon as the agent is within that distance. It is truncated after
`max_steps` steps. Rewards: "sparse" gives `success_reward` on success, else 0; "dense" adds the
geodesic progress (previous - current distance to the class) and `slack` at every step.

Gymnasium's conventions are enforced by the env itself, wrapped or not: `step()` before `reset()` or
after the episode ended (terminated or truncated) raises `ResetNeededError`; an action that is not an
integer in the action space (bools and floats included) raises `InvalidActionError`; every
constructor argument is checked, and a bad one raises a ValueError that names it.
"""

from __future__ import annotations

import math
import numbers
import reprlib
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from vlv.sim import ENV_ID
from vlv.sim.agent import Pose
from vlv.sim.classes import ACTIONS, NUM_CLASSES, STOP, SUCCESS_DISTANCE
from vlv.sim.decor import STYLES
from vlv.sim.episodes import MAX_START_DISTANCE, Episode, make_episode
from vlv.sim.generate import generate_house
from vlv.sim.house import House
from vlv.sim.scene import RENDERERS
from vlv.sim.splits import SPLITS as SPLIT_SIZES
from vlv.sim.splits import split_seeds
from vlv.sim.world import World

MAX_DEPTH = 10.0
REWARDS = ("sparse", "dense")
SPLITS = ("train", "test", "video")
N_ROOMS_RANGE = (4, 14)     # what generate_house accepts for n_rooms = (min, max)


class ResetNeededError(gym.error.ResetNeeded, RuntimeError):
    """step() or render() before reset(), or step() after the episode ended (also a RuntimeError)."""


class InvalidActionError(gym.error.InvalidAction, ValueError):
    """An action outside the action space (also a ValueError)."""


def _show(value: Any) -> str:
    """A short repr of `value` with its type, for error messages."""
    return f"{reprlib.repr(value)} ({type(value).__name__})"


def _is_int(value: Any) -> bool:
    """A Python or numpy integer; bools are not integers here."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _int_arg(name: str, value: Any, low: int) -> int:
    if not _is_int(value) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {_show(value)}")
    return int(value)


def _real_arg(name: str, value: Any) -> float:
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real)
            or not math.isfinite(float(value))):
        raise ValueError(f"{name} must be a finite real number, got {_show(value)}")
    return float(value)


def _items(name: str, value: Any, what: str) -> list[Any]:
    """The items of a non-empty sequence (list, tuple, 1-d array), or a ValueError naming `name`."""
    if (isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray))
            or (isinstance(value, np.ndarray) and value.ndim != 1)):
        raise ValueError(f"{name} must be a non-empty sequence of {what}, got {_show(value)}")
    items = list(value)
    if not items:
        raise ValueError(f"{name} must be a non-empty sequence of {what}, "
                         f"got an empty {type(value).__name__}")
    return items


def check_action(action: Any, space: spaces.Discrete) -> int:
    """`action` as an int when `space` contains it: a Python or numpy integer (or 0-d integer array) in
    range. Anything else, bools and floats included, raises InvalidActionError naming the space."""
    if isinstance(action, (bool, np.bool_)) or not space.contains(action):
        start = int(space.start)
        end = start + int(space.n)
        names = ", ".join(f"{a} {ACTIONS[a]}" for a in range(start, end))
        raise InvalidActionError(f"invalid action {_show(action)}: the action space is {space}, an integer "
                                 f"in [{start}, {end}) ({names}); bools and floats are not actions")
    return int(action)


def _generate(seed: int, n_rooms: tuple[int, int], one_finish: float = 0.0, style: str = "v1") -> House:
    return generate_house(int(seed), tuple(n_rooms), one_finish=one_finish, style=style)


def _check_split(split: str | None, world_seed: int) -> int:
    """`world_seed` as an int, after checking it and `split` (None or one of SPLITS)."""
    if split is not None and split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS} or None")
    return _int_arg("world_seed", world_seed, 0)


def resolve_house_seeds(house_seeds: Sequence[int] | None, split: str | None, world_seed: int,
                        n_houses: int | None) -> list[int]:
    """House seeds given directly (unique non-negative integers), or the first `n_houses` of `split` of
    `world_seed` (all when None); `n_houses` goes with `split` only. Bad arguments raise a ValueError
    that names them."""
    world_seed = _check_split(split, world_seed)
    if house_seeds is not None:
        if n_houses is not None:
            raise ValueError("n_houses picks the first houses of split; it cannot go with house_seeds")
        seeds = []
        for k, s in enumerate(_items("house_seeds", house_seeds, "non-negative integer seeds")):
            if not _is_int(s) or s < 0:
                raise ValueError(f"house_seeds[{k}] must be a non-negative integer seed, got {_show(s)}")
            seeds.append(int(s))
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"house_seeds must be unique, got {seeds}")
        return seeds
    if split is None:
        raise ValueError("ObjectNavEnv needs houses, house_seeds, or split (+ world_seed, n_houses)")
    seeds = list(split_seeds(world_seed, split))
    if n_houses is not None:
        if not _is_int(n_houses) or not 1 <= n_houses <= SPLIT_SIZES[split]:
            raise ValueError(f"n_houses must be an integer in [1, {SPLIT_SIZES[split]}] (the houses of split "
                             f"{split!r}) or None, got {_show(n_houses)}")
        seeds = seeds[:int(n_houses)]
    return seeds


class ObjectNavEnv(gym.Env):
    """Semantic visual navigation (ObjectGoal) in procedural pybullet houses.

    Houses come from `houses` (House objects), `house_seeds`, or `split` + `world_seed` +
    `n_houses` (generated with `generate_house(seed, n_rooms, one_finish=...)`, as `make_split` does).
    With `episodes` (list[Episode]) resets go through them in order (or `options={"episode": ep}`);
    otherwise each reset samples a house, a target class present in it and a start 1-15 m from it
    with the env's `np_random`. `houses` and `house_seeds` exclude each other; `n_houses` goes with
    `split` only. Worlds are built lazily, the last one is kept.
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
                 render_mode: str | None = None, one_finish: float = 0.0, style: str = "v1") -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; expected 'rgb_array' or None")
        if reward not in REWARDS:
            raise ValueError(f"unknown reward {reward!r}; expected one of {REWARDS}")
        if renderer not in RENDERERS:
            raise ValueError(f"unknown renderer {renderer!r}; expected one of {RENDERERS}")
        if not isinstance(allow_stop, (bool, np.bool_)):
            raise ValueError(f"allow_stop must be a bool, got {_show(allow_stop)}")
        self.img_size = _int_arg("img_size", img_size, 1)
        self.max_steps = _int_arg("max_steps", max_steps, 1)
        self.success_reward = _real_arg("success_reward", success_reward)
        self.slack = _real_arg("slack", slack)
        self.grid_resolution = _real_arg("grid_resolution", grid_resolution)
        if self.grid_resolution <= 0:
            raise ValueError(f"grid_resolution must be > 0 metres, got {grid_resolution!r}")
        self.one_finish = _real_arg("one_finish", one_finish)
        if not 0.0 <= self.one_finish <= 1.0:
            raise ValueError(f"one_finish must be a probability in [0, 1], got {one_finish!r}")
        if style not in STYLES:
            raise ValueError(f"unknown house style {style!r}; expected one of {STYLES}")
        self.style = style
        lo, hi = N_ROOMS_RANGE
        pair = isinstance(n_rooms, (Sequence, np.ndarray)) and not isinstance(n_rooms, str)
        rooms = n_rooms if pair else ()
        if len(rooms) != 2 or not all(_is_int(n) for n in rooms) or not lo <= rooms[0] <= rooms[1] <= hi:
            raise ValueError(f"n_rooms must be (min, max) integers with {lo} <= min <= max <= {hi}, "
                             f"got {_show(n_rooms)}")
        self.n_rooms = (int(rooms[0]), int(rooms[1]))
        self._houses: dict[int, House] = {}
        if houses is not None:
            if house_seeds is not None:
                raise ValueError("give houses or house_seeds, not both")
            if n_houses is not None:
                raise ValueError("n_houses picks the first houses of split; it cannot go with houses")
            _check_split(split, world_seed)                 # a label here; checked all the same
            for k, h in enumerate(_items("houses", houses, "House objects (e.g. [generate_house(1)])")):
                if not isinstance(h, House):
                    raise ValueError(f"houses[{k}] must be a House, got {_show(h)}")
                if h.seed in self._houses:
                    raise ValueError(f"two houses share seed {h.seed}; house seeds must be unique")
                self._houses[h.seed] = h
            self.house_seeds = list(self._houses)
        else:
            self.house_seeds = resolve_house_seeds(house_seeds, split, world_seed, n_houses)
        self.split = split or "custom"
        self.reward_type, self.allow_stop = reward, bool(allow_stop)
        self.renderer, self.render_mode = renderer, render_mode
        self.episodes: list[Episode] | None = None
        if episodes is not None:
            self.episodes = _items("episodes", episodes, "Episode objects (or None to sample episodes)")
            for k, ep in enumerate(self.episodes):
                if not isinstance(ep, Episode):
                    raise ValueError(f"episodes[{k}] must be an Episode, got {_show(ep)}")
                if ep.house_seed not in self.house_seeds:
                    raise ValueError(f"episodes[{k}] is in house {ep.house_seed}, which is not among this "
                                     f"env's houses {self.house_seeds}")
        self._next_episode = 0
        s = self.img_size
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (s, s, 3), np.uint8),
            "depth": spaces.Box(0.0, MAX_DEPTH, (s, s, 1), np.float32),
            "goal": spaces.Discrete(NUM_CLASSES),
        })
        self.action_space: spaces.Discrete = spaces.Discrete(len(ACTIONS))
        self._world: World | None = None
        self._world_seed: int | None = None
        self._starts: dict[int, np.ndarray] = {}
        self._rgb: np.ndarray | None = None
        self.episode: Episode | None = None
        self.pose: Pose | None = None
        self._ended: str | None = "call reset() before step()"     # why step() needs a reset first

    # ------------------------------------------------------------------ worlds and episodes
    @property
    def world(self) -> World:
        if self._world is None:
            raise ResetNeededError("call reset() before using the environment")
        return self._world

    def _house(self, seed: int) -> House:
        if seed in self._houses:
            return self._houses[seed]
        if self._houses and seed not in self.house_seeds:
            raise ValueError(f"episode house seed {seed} is not among this env's houses {self.house_seeds}")
        return _generate(seed, self.n_rooms, self.one_finish, self.style)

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
            raise ResetNeededError("call reset() before step()")
        frame = self.world.observe(self.pose)
        self._rgb = frame.rgb
        depth = np.minimum(frame.depth, MAX_DEPTH)[..., None]
        return {"rgb": frame.rgb, "depth": depth, "goal": int(self.episode.target)}

    def _info(self, distance: float, collided: bool, success: bool) -> dict[str, Any]:
        if self.pose is None:
            raise ResetNeededError("call reset() before step()")
        return {"pose": tuple(self.pose), "distance_to_goal": float(distance), "collided": bool(collided),
                "success": bool(success), "episode": self.episode}

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        self._ended = "the last reset() failed; call reset() before step()"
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
        out = self._obs(), self._info(self._distance, False, False)
        self._ended = None
        return out

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """One action; ResetNeededError before reset() or once the episode has ended (terminated or
        truncated), InvalidActionError for anything but an integer in the action space."""
        if self._ended is not None:
            raise ResetNeededError(self._ended)
        action = check_action(action, self.action_space)
        ep, grid = self.episode, self.world.grid
        if ep is None or self.pose is None:
            raise ResetNeededError("call reset() before step()")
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
        if terminated or truncated:
            how = "terminated" if terminated else f"was truncated at max_steps={self.max_steps}"
            self._ended = f"the episode {how}; call reset() before step()"
        return self._obs(), float(reward), bool(terminated), bool(truncated), info

    def get_action_meanings(self) -> list[str]:
        """The actions' names in action order: ["forward", "left", "right", "stop"]."""
        return list(ACTIONS[: int(self.action_space.n)])

    def render(self) -> np.ndarray | None:
        """A copy of the last RGB observation (render_mode "rgb_array"; ResetNeededError before reset()).
        Without a render_mode it warns (gymnasium.logger) and returns None, as gymnasium's envs do."""
        if self.render_mode is None:
            env_id = self.spec.id if self.spec is not None else ENV_ID
            gym.logger.warn("You are calling render method without specifying any render mode, so it returns "
                            "None. You can specify the render_mode at initialization, "
                            f'e.g. gym.make("{env_id}", render_mode="rgb_array")')
            return None
        if self._rgb is None:
            raise ResetNeededError("call reset() before render()")
        return self._rgb.copy()

    def close(self) -> None:
        """Closes the world (a later reset() builds it again); closing twice is fine."""
        if self._world is not None:
            self._world.close()
            self._world, self._world_seed = None, None
        self._ended = "the env was closed; call reset() before step()"
