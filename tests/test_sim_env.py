"""The gymnasium ObjectNav environment: API conformance (gymnasium's conventions), vectorisation,
rewards, termination, and argument checks with known answers."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker

import vlv.sim
from vlv.rl.envs import MoveOnly
from vlv.sim.agent import Pose
from vlv.sim.classes import FORWARD, LEFT, RIGHT, STOP, class_index
from vlv.sim.env import InvalidActionError, ObjectNavEnv, ResetNeededError
from vlv.sim.episodes import make_episode
from vlv.sim.fixtures import two_room_house
from vlv.sim.splits import split_seeds

TOILET = class_index("toilet")
# 1.2 m west of the toilet's footprint, facing it: one FORWARD step reaches it (0.95 m)
NEAR_TOILET = make_episode(0, 0, "test", Pose(6.3, 0.4, 0.0), TOILET, 1.2)


def make_env(**kw) -> ObjectNavEnv:
    kw.setdefault("img_size", 32)
    return ObjectNavEnv(houses=[two_room_house()], **kw)


def test_check_env_and_spaces() -> None:
    env = make_env(max_steps=30)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert obs["rgb"].shape == (32, 32, 3) and obs["rgb"].dtype == np.uint8
    assert obs["depth"].shape == (32, 32, 1) and obs["depth"].dtype == np.float32
    assert obs["depth"].min() >= 0.0 and obs["depth"].max() <= 10.0
    assert obs["goal"] == info["episode"].target
    assert info["distance_to_goal"] == pytest.approx(info["episode"].start_distance, abs=1e-3)
    obs2, info2 = env.reset(seed=3)                       # same seed, same episode and frame
    assert info2["episode"] == info["episode"] and np.array_equal(obs2["rgb"], obs["rgb"])
    env.close()
    assert vlv.sim.ENV_ID in gym.registry
    made = gym.make(vlv.sim.ENV_ID, houses=[two_room_house()], img_size=24, max_steps=10)
    obs, _ = made.reset(seed=0)
    assert obs["rgb"].shape == (24, 24, 3)
    made.close()


def test_stop_success_sparse_and_dense() -> None:
    env = make_env(episodes=[NEAR_TOILET])
    env.reset()
    _, r, term, trunc, info = env.step(STOP)              # 1.2 m away: stopping fails
    assert term and not trunc and not info["success"] and r == 0.0
    env.reset()
    _, r, term, _, info = env.step(FORWARD)
    assert not term and r == 0.0 and info["distance_to_goal"] == pytest.approx(0.95, abs=0.03)
    _, r, term, _, info = env.step(STOP)
    assert term and info["success"] and r == pytest.approx(2.5)
    dense = make_env(episodes=[NEAR_TOILET], reward="dense", slack=-0.01)
    dense.reset()
    _, r, _, _, _ = dense.step(FORWARD)                   # 0.25 m of geodesic progress
    assert r == pytest.approx(0.25 - 0.01, abs=0.02)
    _, r, _, _, _ = dense.step(LEFT)
    assert r == pytest.approx(-0.01, abs=1e-6)


def test_oracle_stop_and_truncation() -> None:
    env = make_env(episodes=[NEAR_TOILET], allow_stop=False, max_steps=4)
    env.reset()
    _, _, term, _, info = env.step(STOP)                  # a no-op under oracle stop
    assert not term and info["pose"] == tuple(NEAR_TOILET.start)
    _, r, term, _, info = env.step(FORWARD)               # reaching ends the episode
    assert term and info["success"] and r == pytest.approx(2.5)
    env.reset()
    flags = [env.step(LEFT)[2:4] for _ in range(4)]
    assert flags[:3] == [(False, False)] * 3 and flags[3] == (False, True)


def test_collision_reported() -> None:
    facing_wall = make_episode(0, 0, "test", Pose(3.7, 1.0, 0.0), TOILET, 5.0)
    env = make_env(episodes=[facing_wall])
    env.reset()
    _, _, _, _, info = env.step(FORWARD)
    assert info["collided"] and info["pose"] == tuple(facing_wall.start)


def _env_fn() -> ObjectNavEnv:
    return ObjectNavEnv(houses=[two_room_house()], img_size=24, max_steps=8)


def test_async_vector_env_two_processes() -> None:
    envs = gym.vector.AsyncVectorEnv([_env_fn, _env_fn])
    try:
        obs, info = envs.reset(seed=[0, 1])
        assert obs["rgb"].shape == (2, 24, 24, 3) and obs["goal"].shape == (2,)
        for _ in range(10):                               # crosses the 8-step truncation (autoreset)
            obs, r, term, trunc, info = envs.step(np.array([FORWARD, LEFT]))
            assert r.shape == (2,) and np.isfinite(info["distance_to_goal"]).all()
        assert obs["depth"].shape == (2, 24, 24, 1)
    finally:
        envs.close()


TWO_ROOMS = two_room_house()
H = {"houses": [TWO_ROOMS]}
OTHER_HOUSE = make_episode(99, 0, "test", Pose(6.3, 0.4, 0.0), TOILET, 1.2)


@pytest.mark.parametrize("kwargs, match", [
    ({}, "needs houses, house_seeds, or split"),
    ({"houses": 0}, r"houses must be a non-empty sequence of House objects .*got 0 \(int\)"),
    ({"houses": []}, "houses must be a non-empty sequence.*empty list"),
    ({"houses": TWO_ROOMS}, r"houses must be a non-empty sequence.*\(House\)"),
    ({"houses": [TWO_ROOMS, 3]}, r"houses\[1\] must be a House, got 3 \(int\)"),
    ({"houses": [TWO_ROOMS, TWO_ROOMS]}, "share seed 0"),
    ({"houses": [TWO_ROOMS], "house_seeds": [1]}, "houses or house_seeds, not both"),
    ({"houses": [TWO_ROOMS], "n_houses": 1}, "n_houses"),
    ({"house_seeds": 5}, r"house_seeds must be a non-empty sequence.*got 5 \(int\)"),
    ({"house_seeds": "12"}, r"house_seeds must be a non-empty sequence.*\(str\)"),
    ({"house_seeds": [1, 2.5]}, r"house_seeds\[1\] must be a non-negative integer seed, got 2.5"),
    ({"house_seeds": [1, -1]}, r"house_seeds\[1\] must be a non-negative integer"),
    ({"house_seeds": [True]}, r"house_seeds\[0\] must be a non-negative integer"),
    ({"house_seeds": [3, 3]}, "house_seeds must be unique"),
    ({"house_seeds": [1], "n_houses": 1}, "n_houses .* cannot go with house_seeds"),
    ({"split": "validation"}, "unknown split 'validation'"),
    ({"split": "train", "n_houses": 0}, r"n_houses must be an integer in \[1, 15\]"),
    ({"split": "test", "n_houses": 6}, r"n_houses must be an integer in \[1, 5\]"),
    ({"split": "test", "n_houses": 2.0}, "n_houses must be an integer"),
    ({"split": "test", "world_seed": -1}, "world_seed must be an integer >= 0"),
    ({"split": "test", "world_seed": 1.5}, "world_seed must be an integer >= 0"),
    ({**H, "world_seed": "0"}, "world_seed"),
    ({**H, "img_size": -8}, "img_size must be an integer >= 1, got -8"),
    ({**H, "img_size": 32.0}, "img_size"),
    ({**H, "img_size": True}, r"img_size .*True \(bool\)"),
    ({**H, "max_steps": 0}, "max_steps must be an integer >= 1"),
    ({**H, "max_steps": 2.5}, "max_steps"),
    ({**H, "reward": "shaped"}, "unknown reward 'shaped'"),
    ({**H, "success_reward": "big"}, "success_reward must be a finite real number"),
    ({**H, "success_reward": math.nan}, "success_reward"),
    ({**H, "slack": math.inf}, "slack must be a finite real number"),
    ({**H, "slack": False}, "slack"),
    ({**H, "allow_stop": "no"}, r"allow_stop must be a bool, got 'no' \(str\)"),
    ({**H, "allow_stop": 1}, "allow_stop must be a bool"),
    ({**H, "episodes": []}, "episodes must be a non-empty sequence"),
    ({**H, "episodes": [1]}, r"episodes\[0\] must be an Episode"),
    ({**H, "episodes": [OTHER_HOUSE]}, r"episodes\[0\] is in house 99, which is not among .* \[0\]"),
    ({**H, "renderer": "opengl"}, "unknown renderer 'opengl'"),
    ({**H, "grid_resolution": 0}, "grid_resolution must be > 0"),
    ({**H, "grid_resolution": "fine"}, "grid_resolution must be a finite real number"),
    ({**H, "n_rooms": (2, 3)}, r"n_rooms must be \(min, max\) integers with 4 <= min <= max <= 14"),
    ({**H, "n_rooms": 5}, "n_rooms"),
    ({**H, "n_rooms": (5, 12, 14)}, "n_rooms"),
    ({**H, "n_rooms": (12, 5)}, "n_rooms"),
    ({**H, "n_rooms": (5.0, 12)}, "n_rooms"),
    ({**H, "render_mode": "human"}, "unknown render_mode 'human'"),
    ({**H, "one_finish": 2}, r"one_finish must be a probability in \[0, 1\]"),
    ({**H, "one_finish": -0.1}, "one_finish"),
])
def test_bad_arguments_name_the_argument(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        ObjectNavEnv(**kwargs)


def test_arguments_of_numpy_and_sequence_types_are_accepted() -> None:
    env = ObjectNavEnv(house_seeds=np.array([5, 6]), img_size=np.int64(24), max_steps=np.int32(7),
                       success_reward=3, slack=np.float32(-0.5), allow_stop=np.True_, n_rooms=[5, 12],
                       grid_resolution=0.1, one_finish=1)
    assert env.house_seeds == [5, 6] and all(type(s) is int for s in env.house_seeds)
    assert (env.img_size, env.max_steps, env.n_rooms) == (24, 7, (5, 12)) and type(env.img_size) is int
    assert (env.success_reward, env.slack, env.allow_stop, env.one_finish) == (3.0, -0.5, True, 1.0)
    assert ObjectNavEnv(split="test", n_houses=np.int64(2)).house_seeds == split_seeds(0, "test")[:2]
    env.close()


def test_step_needs_reset_before_the_first_and_after_the_last_step() -> None:
    env = make_env(episodes=[NEAR_TOILET], max_steps=2)
    with pytest.raises(ResetNeededError, match=r"call reset\(\) before step\(\)"):
        env.step(FORWARD)
    env.reset()
    *_, term, trunc, info = env.step(STOP)
    assert term and not trunc and not info["success"]
    for a in (FORWARD, STOP):                             # neither moves the robot nor restarts the episode
        with pytest.raises(ResetNeededError, match=r"the episode terminated; call reset\(\) before step\(\)"):
            env.step(a)
    assert env.pose == NEAR_TOILET.start and env.steps == 1
    with pytest.raises(gym.error.ResetNeeded):           # gymnasium's own error type, and a RuntimeError
        env.step(FORWARD)
    env.reset()
    flags = [env.step(LEFT)[2:4] for _ in range(2)]       # truncated at max_steps=2
    assert flags == [(False, False), (False, True)]
    with pytest.raises(RuntimeError, match="truncated at max_steps=2"):
        env.step(LEFT)
    env.reset()
    assert env.step(FORWARD)[4]["distance_to_goal"] == pytest.approx(0.95, abs=0.03)   # a new episode
    env.close()
    with pytest.raises(ResetNeededError, match="closed"):
        env.step(FORWARD)
    assert env.reset()[1]["episode"] == NEAR_TOILET       # a closed env comes back on reset()
    env.close()


@pytest.mark.parametrize("action", [True, False, np.True_, 1.0, np.float32(1.0), 4, -1, "1", None,
                                    np.array([1]), np.array(1.0)])
def test_invalid_actions_name_the_action_space(action) -> None:
    env = make_env(episodes=[NEAR_TOILET])
    env.reset()
    with pytest.raises(InvalidActionError, match=r"invalid action .*the action space is Discrete\(4\).*"
                                                 r"0 forward, 1 left, 2 right, 3 stop"):
        env.step(action)
    assert isinstance(InvalidActionError("x"), (ValueError, gym.error.InvalidAction))
    assert env.pose == NEAR_TOILET.start and env.steps == 0   # a refused action changes nothing
    env.close()


def test_numpy_integer_actions_and_action_meanings() -> None:
    env = make_env(episodes=[NEAR_TOILET])
    assert env.get_action_meanings() == ["forward", "left", "right", "stop"]
    meanings = env.get_action_meanings()
    assert (meanings[FORWARD], meanings[LEFT], meanings[RIGHT], meanings[STOP]) == ("forward", "left",
                                                                                  "right", "stop")
    assert len(meanings) == env.action_space.n
    env.reset()
    for a in (np.int64(LEFT), np.int32(LEFT), np.uint8(LEFT), np.array(LEFT)):
        env.step(a)                                       # each turns left by 30 degrees
    assert env.pose is not None and env.pose.yaw == pytest.approx(4 * math.pi / 6)
    *_, term, _, _ = env.step(np.int64(STOP))
    assert term
    env.close()
    move = MoveOnly(make_env(episodes=[NEAR_TOILET], allow_stop=False))
    assert move.get_action_meanings() == ["forward", "left", "right"]
    move.reset()
    for bad in (True, 3, 1.0):
        with pytest.raises(InvalidActionError, match=r"Discrete\(3\).*\(0 forward, 1 left, 2 right\);"):
            move.step(bad)
    assert move.step(np.int64(FORWARD))[2]                # oracle stop: one step reaches the toilet
    move.close()


def test_render_warns_without_a_render_mode_and_copies_the_frame() -> None:
    env = make_env(episodes=[NEAR_TOILET])
    env.reset()
    hint = r'without specifying any render mode.*gym.make\("vlv/ObjectNav-v0", render_mode="rgb_array"\)'
    with pytest.warns(UserWarning, match=hint):
        assert env.render() is None
    env.close()
    env = make_env(episodes=[NEAR_TOILET], render_mode="rgb_array")
    with pytest.raises(ResetNeededError, match=r"reset\(\) before render\(\)"):
        env.render()
    obs, _ = env.reset()
    frame = env_render_passive_checker(env)               # gymnasium's own check of an rgb_array frame
    assert np.array_equal(frame, obs["rgb"]) and frame is not obs["rgb"]
    obs, *_ = env.step(LEFT)
    assert np.array_equal(env.render(), obs["rgb"]) and not np.array_equal(frame, obs["rgb"])
    env.close()


def test_step_before_reset_and_an_out_of_range_action() -> None:
    env = make_env()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(FORWARD)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(7)
    assert math.isfinite(env.step(LEFT)[4]["distance_to_goal"])
    env.close()


def test_env_from_a_split() -> None:
    env = ObjectNavEnv(split="test", world_seed=0, n_houses=2, img_size=24, max_steps=5)
    assert env.house_seeds == split_seeds(0, "test")[:2]
    _, info = env.reset(seed=0)
    assert info["episode"].house_seed in env.house_seeds and info["episode"].split == "test"
    assert env.world.grid.is_navigable(*info["pose"][:2])
    for _ in range(5):
        *_, trunc, info = env.step(LEFT)
    assert trunc
    env.close()


@pytest.mark.slow
def test_sim_benchmark_prints_the_json_figures(capsys) -> None:
    import json

    from vlv.bench import sim as bench

    bench.main(["--frames", "0.04", "--gen-houses", "1", "--sizes", "128"])
    last = capsys.readouterr().out.strip().splitlines()[-1]
    figures = json.loads(last)
    for key in ("raw_fps_128", "env_fps_128", "env_over_raw_128", "parallel_speedup_128",
                "gen_s_per_house", "env_mem_mb"):
        assert key in figures and figures[key] > 0, key
    ratio = figures["env_fps_128"] / figures["raw_fps_128"]
    assert figures["env_over_raw_128"] == pytest.approx(ratio, rel=0.02)
