"""The registered gymnasium id works with its defaults (the E_train houses of world seed 0)."""

from __future__ import annotations

import gymnasium as gym
from gymnasium.utils.env_checker import check_env

import vlv.sim
from vlv.sim.splits import split_seeds


def test_make_without_arguments_passes_check_env() -> None:
    env = gym.make(vlv.sim.ENV_ID)
    try:
        base = env.unwrapped
        assert base.house_seeds == list(split_seeds(0, "train")) and len(base.house_seeds) == 15
        check_env(base, skip_render_check=True)
        obs, _ = env.reset(seed=3)
        assert obs["rgb"].shape == (64, 64, 3) and env.observation_space.contains(obs)
    finally:
        env.close()


def test_explicit_houses_take_precedence_over_defaults() -> None:
    env = gym.make(vlv.sim.ENV_ID, house_seeds=[5, 6], img_size=32)
    try:
        assert env.unwrapped.house_seeds == [5, 6] and env.unwrapped.img_size == 32
    finally:
        env.close()
