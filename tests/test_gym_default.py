"""The registered gymnasium id: it works with its defaults (the E_train houses of world seed 0) and keeps
gymnasium's conventions through the wrappers `gym.make` and `gym.make_vec` add."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vlv.sim
from vlv.sim.classes import FORWARD, LEFT, STOP
from vlv.sim.env import InvalidActionError, ResetNeededError
from vlv.sim.fixtures import two_room_house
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
    with pytest.raises(ValueError, match="house_seeds must be a non-empty sequence"):
        gym.make(vlv.sim.ENV_ID, house_seeds=5)
    with pytest.raises(ValueError, match="houses must be a non-empty sequence of House objects"):
        gym.make(vlv.sim.ENV_ID, houses=0)


def test_conventions_hold_through_the_wrappers_of_make() -> None:
    env = gym.make(vlv.sim.ENV_ID, houses=[two_room_house()], img_size=16)
    try:
        check_env(env.unwrapped)                          # its render and close checks included
        assert env.get_wrapper_attr("get_action_meanings")() == ["forward", "left", "right", "stop"]
        with pytest.raises(gym.error.ResetNeeded):
            env.step(FORWARD)
        env.reset(seed=0)
        with pytest.raises(InvalidActionError, match=r"the action space is Discrete\(4\)"):
            env.step(True)
        *_, term, _, _ = env.step(STOP)
        assert term
        with pytest.raises(ResetNeededError, match="terminated"):
            env.step(FORWARD)
        with pytest.warns(UserWarning, match="without specifying any render mode"):
            assert env.render() is None
        env.reset(seed=0)
        assert env.step(np.int64(LEFT))[2:4] == (False, False)
    finally:
        env.close()


def test_vector_env_autoresets_a_terminated_episode() -> None:
    venv = gym.make_vec(vlv.sim.ENV_ID, num_envs=1, vectorization_mode="sync",
                        houses=[two_room_house()], img_size=16)
    try:
        venv.reset(seed=0)
        _, _, term, trunc, _ = venv.step(np.array([STOP]))
        assert term.tolist() == [True] and trunc.tolist() == [False]
        _, reward, term, trunc, _ = venv.step(np.array([FORWARD]))  # NEXT_STEP autoreset: a reset, no step
        assert term.tolist() == [False] and trunc.tolist() == [False] and reward.tolist() == [0.0]
        _, _, term, _, _ = venv.step(np.array([LEFT]))
        assert term.tolist() == [False]
    finally:
        venv.close()
