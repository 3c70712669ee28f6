"""Training environments for PPO: `vlv/ObjectNav-v0` with move-only actions and episode statistics.

- `MoveOnly`: with the paper's oracle-stop training (`allow_stop=False`) the policy has just the 3
  move actions (FORWARD, LEFT, RIGHT keep their indices), so it never spends steps on a no-op STOP.
- `EpisodeStats`: adds `info["nav"] = {success, spl, path_length, steps}` when an episode ends, the
  numbers the training curves plot (SPL as `vlv.sim.metrics.spl`, Anderson et al. 2018), and
  plays SB3's `Monitor`: `info["episode"]` becomes `{r: return, l: length, t: seconds}` at the end
  (the env's Episode object moves to `info["nav_episode"]`, since SB3 reads the "episode" key).
- `make_vec_env`: `n_envs` copies in one process (1) or in subprocesses (> 1), SB3's VecEnv API.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
from gymnasium import spaces

from vlv.sim.classes import ACTIONS, NUM_MOVE_ACTIONS
from vlv.sim.env import ObjectNavEnv, check_action
from vlv.sim.metrics import reference_length, spl

_MOVES = spaces.Discrete(NUM_MOVE_ACTIONS)      # checks actions only (each MoveOnly has its own space)


class MoveOnly(gym.ActionWrapper):
    """Discrete(3) actions FORWARD, LEFT, RIGHT (the same indices in the wrapped env)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.action_space = spaces.Discrete(NUM_MOVE_ACTIONS)

    def action(self, action: Any) -> int:
        """The same action for the wrapped env; InvalidActionError (`vlv.sim.env.check_action`) otherwise."""
        return check_action(action, _MOVES)

    def get_action_meanings(self) -> list[str]:
        """["forward", "left", "right"]."""
        return list(ACTIONS[:NUM_MOVE_ACTIONS])


def _move_episode(info: dict[str, Any]) -> dict[str, Any]:
    info = dict(info)
    info["nav_episode"] = info.pop("episode", None)
    return info


class EpisodeStats(gym.Wrapper):
    """Tracks the path length of each episode and reports success and SPL in `info["nav"]` at its end."""

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        info = _move_episode(info)
        self._pose = info["pose"]
        self._path, self._steps, self._return, self._t0 = 0.0, 0, 0.0, time.perf_counter()
        ep = info["nav_episode"]
        self._shortest = reference_length(float(ep.start_distance))  # the paper's SPL reference
        return obs, info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = _move_episode(info)
        pose = info["pose"]
        self._path += math.hypot(pose[0] - self._pose[0], pose[1] - self._pose[1])
        self._pose, self._steps, self._return = pose, self._steps + 1, self._return + float(reward)
        if terminated or truncated:
            ok = bool(info["success"])
            info["episode"] = {"r": self._return, "l": self._steps, "t": time.perf_counter() - self._t0}
            info["nav"] = {
                "success": float(ok),
                "spl": spl(ok, self._shortest, self._path),
                "path_length": self._path,
                "steps": self._steps,
            }
        return obs, reward, terminated, truncated, info


def make_env(env_kwargs: Mapping[str, Any]) -> gym.Env:
    """One training env: `ObjectNavEnv(**env_kwargs)`, move-only when STOP is not allowed, with stats."""
    nav = ObjectNavEnv(**dict(env_kwargs))
    env: gym.Env = nav
    if not nav.allow_stop:
        env = MoveOnly(env)
    return EpisodeStats(env)


class EnvFn:
    """A picklable `() -> env` for subprocess vector envs."""

    def __init__(self, env_kwargs: Mapping[str, Any]) -> None:
        self.env_kwargs = dict(env_kwargs)

    def __call__(self) -> gym.Env:
        return make_env(self.env_kwargs)


def make_vec_env(
    env_kwargs: Mapping[str, Any] | list[Mapping[str, Any]],
    n_envs: int = 1,
    seed: int = 0,
    start_method: str = "forkserver",
) -> Any:
    """`n_envs` environments as an SB3 VecEnv (DummyVecEnv for 1, SubprocVecEnv otherwise), seeded
    `seed, seed+1, ...`. `env_kwargs` may be one mapping for all or a list with one per env."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if n_envs < 1:
        raise ValueError(f"model.n_envs must be >= 1, got {n_envs}")
    kws = list(env_kwargs) if isinstance(env_kwargs, list) else [env_kwargs] * n_envs
    if len(kws) != n_envs:
        raise ValueError(f"got {len(kws)} env configs for n_envs={n_envs}")
    fns: list[Callable[[], gym.Env]] = [EnvFn(k) for k in kws]
    venv = DummyVecEnv(fns) if n_envs == 1 else SubprocVecEnv(fns, start_method=start_method)
    venv.seed(int(seed))
    return venv


def split_houses(house_seeds: list[int], n_envs: int) -> list[list[int]]:
    """Deal houses round-robin to envs (each env cycles over fewer houses: fewer World rebuilds);
    with fewer houses than envs every env gets them all."""
    if len(house_seeds) < n_envs:
        return [list(house_seeds) for _ in range(n_envs)]
    return [list(house_seeds[i::n_envs]) for i in range(n_envs)]
