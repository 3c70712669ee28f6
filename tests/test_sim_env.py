"""The gymnasium ObjectNav environment: API conformance, vectorisation, rewards and termination."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vlv.sim
from vlv.sim.agent import Pose
from vlv.sim.classes import FORWARD, LEFT, STOP, class_index
from vlv.sim.env import ObjectNavEnv
from vlv.sim.episodes import make_episode
from vlv.sim.fixtures import two_room_house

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


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="split"):
        ObjectNavEnv(split="validation")
    with pytest.raises(ValueError, match="img_size"):
        make_env(img_size=-8)
    with pytest.raises(ValueError, match="reward"):
        make_env(reward="shaped")
    with pytest.raises(ValueError, match="renderer"):
        make_env(renderer="opengl")
    with pytest.raises(ValueError, match="houses"):
        ObjectNavEnv()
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
    from vlv.sim.splits import split_seeds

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
