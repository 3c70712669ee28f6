"""End-to-end RL: encoders, env wrappers, and PPO learning a near goal far better than a random policy."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from gymnasium import spaces
from lightning.pytorch.loggers import CSVLogger

from vlv.evaluate.loop import run_episodes
from vlv.evaluate.runner import HouseWorlds
from vlv.rl.agent import PPOAgent, PPOAgentFactory, load_ppo, model_meta
from vlv.rl.envs import EpisodeStats, MoveOnly, make_env
from vlv.rl.policy import NavEncoder, SimpleCNN
from vlv.rl.ppo import train_ppo
from vlv.sim.agent import Pose
from vlv.sim.classes import FORWARD, LEFT, NUM_CLASSES, RIGHT, TARGET_CLASSES
from vlv.sim.episodes import make_episode
from vlv.sim.fixtures import two_room_house
from vlv.sim.world import World

BED = TARGET_CLASSES.index("bed")
SIZE = 16




def _space(size: int = SIZE) -> spaces.Dict:
    return spaces.Dict(
        {
            "rgb": spaces.Box(0.0, 1.0, (3, size, size)),
            "depth": spaces.Box(0.0, 10.0, (size, size, 1)),
            "goal": spaces.Discrete(NUM_CLASSES),
        }
    )


@pytest.mark.parametrize(
    "sensors, rgb", [("rgbd", "resnet"), ("rgbd", "3cnn"), ("rgb", "resnet"), ("depth", "3cnn")]
)
def test_encoders_give_features_of_the_configured_size(sensors, rgb):
    enc = NavEncoder(_space(), sensors, rgb, "small", 8, 4, cnn_dim=24, features_dim=20)
    obs = {
        "rgb": torch.rand(3, 3, SIZE, SIZE),
        "depth": torch.rand(3, SIZE, SIZE, 1) * 10,
        "goal": torch.eye(NUM_CLASSES)[[0, 2, 4]],
    }
    f = enc(obs)
    assert f.shape == (3, 20) and (f >= 0).all()
    assert (enc.rgb is None) == (sensors == "depth") and (enc.depth is None) == (sensors == "rgb")
    obs2 = {**obs, "goal": torch.eye(NUM_CLASSES)[[1, 3, 0]]}
    assert not torch.allclose(enc(obs2), f)  # the goal one-hot reaches the features


def test_simple_cnn_is_habitats_at_36_px_and_rejects_tiny_images():
    assert SimpleCNN(1, 64).convs == ((8, 4), (4, 2), (3, 1))
    assert SimpleCNN(1, 24).convs == ((3, 2), (3, 2), (3, 1))
    with pytest.raises(ValueError, match="15 px"):
        SimpleCNN(1, 12)
    with pytest.raises(ValueError, match="model.sensors"):
        NavEncoder(_space(), "thermal")


def _episode(world: World, x: float, y: float, yaw: float):
    return make_episode(0, 0, "train", Pose(x, y, yaw), BED, world.grid.distance_to_class(x, y, BED))


def test_wrappers_move_only_and_report_success_and_spl():
    house = two_room_house()
    world = World(house, SIZE)
    ep = _episode(world, 3.4, 3.0, math.pi)  # facing the bed's east edge (x = 2.0) from 1.4 m
    world.close()
    env = make_env(
        {
            "houses": [house],
            "episodes": [ep],
            "img_size": SIZE,
            "max_steps": 5,
            "allow_stop": False,
            "reward": "dense",
        }
    )
    assert isinstance(env, EpisodeStats) and isinstance(env.env, MoveOnly)
    assert env.action_space == spaces.Discrete(3)
    obs, info = env.reset()
    assert "episode" not in info and info["nav_episode"] == ep
    _, r1, term, _, info = env.step(FORWARD)
    assert not term and r1 == pytest.approx(0.25 - 0.01, abs=1e-3)
    _, r2, term, _, info = env.step(FORWARD)  # 0.9 m from the bed: success
    assert term and info["nav"]["success"] == 1.0
    assert info["nav"]["path_length"] == pytest.approx(0.5, abs=1e-6)
    # the paper's reference is the 1.4 m start distance, longer than the 0.5 m walked: SPL 1
    assert info["nav"]["spl"] == pytest.approx(1.0)
    assert info["episode"]["l"] == 2 and info["episode"]["r"] == pytest.approx(r1 + r2)
    with pytest.raises(ValueError, match="invalid action"):
        env.step(3)
    env.close()


class RandomMoves:
    """Uniform random FORWARD/LEFT/RIGHT, seeded per run: the baseline PPO must beat."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def reset(self, episode, world=None) -> None:
        pass

    def act(self, obs) -> int:
        return int(self.rng.choice([FORWARD, LEFT, RIGHT]))


TINY_POLICY = {
    "sensors": "rgbd",
    "rgb_encoder": "resnet",
    "rgb_arch": "small",
    "rgb_width": 8,
    "rgb_layers": 2,
    "cnn_dim": 32,
    "features_dim": 32,
    "lstm_hidden": 32,
    "pretrained_path": None,
    "lr": 1.5e-3,
    "n_steps": 64,
    "n_minibatches": 2,
    "n_epochs": 4,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.01,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
    "device": "cpu",
}


def test_ppo_learns_a_near_goal_far_better_than_random(tmp_path):
    """Bed 1.4 m west of the start, the agent facing north or south: 3 turns the right way, 2 steps.

    (1536 frames learn it for seeds 0-3; a uniform random policy succeeds about a quarter of the time.)"""
    house = two_room_house()
    world = World(house, SIZE)
    eps = [_episode(world, 3.4, 3.0, math.pi / 2), _episode(world, 3.4, 3.0, -math.pi / 2)]
    world.close()
    env = {
        "houses": [house],
        "episodes": eps,
        "img_size": SIZE,
        "max_steps": 12,
        "reward": "dense",
        "allow_stop": False,
    }
    logger = CSVLogger(str(tmp_path / "logs"), name="ppo", version="")
    path = train_ppo(
        TINY_POLICY, env, tmp_path / "ppo", frames=1536, loggers=[logger], n_envs=1, seed=0, progress=False
    )
    meta = model_meta(path)
    assert meta["frames"] == 1536 and meta["n_actions"] == 3 and meta["reward"] == "dense"

    worlds = HouseWorlds(SIZE, houses={house.seed: house})
    learned = [
        r.oracle_stop["success"]
        for seed in range(4)
        for r in run_episodes(PPOAgentFactory(str(path), seed=seed), eps, worlds, stop="oracle", max_steps=12)
    ]
    rand = [
        r.oracle_stop["success"]
        for seed in range(10)
        for r in run_episodes(lambda s=seed: RandomMoves(s), eps, worlds, stop="oracle", max_steps=12)
    ]
    assert np.mean(learned) >= 0.75, learned
    assert np.mean(learned) >= np.mean(rand) + 0.4, (np.mean(learned), np.mean(rand))

    # the training curve (success and SPL against frames) reached the logger
    import csv

    with open(tmp_path / "logs" / "ppo" / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    curve = [(int(r["step"]), float(r["nav/success"])) for r in rows if r.get("nav/success")]
    assert len(curve) >= 10 and curve[-1][0] == 1536
    assert any(r.get("nav/spl") for r in rows) and any(r.get("train/value_loss") for r in rows)
    assert json.loads((tmp_path / "ppo" / "ppo.json").read_text())["curve"][-1]["frames"] == 1536


def test_agent_carries_its_recurrent_state_and_is_reproducible(tmp_path):
    house = two_room_house()
    world = World(house, 24)
    ep = _episode(world, 3.4, 3.0, math.pi / 2)
    env = {
        "houses": [house],
        "episodes": [ep],
        "img_size": 24,
        "max_steps": 6,
        "reward": "sparse",
        "allow_stop": True,
    }
    path = train_ppo({**TINY_POLICY, "n_steps": 16}, env, tmp_path, frames=16, progress=False)
    agent = PPOAgent(load_ppo(path), seed=3)
    assert agent.n_actions == 4  # allow_stop=True keeps STOP
    frame = world.observe(ep.start)
    obs = {"rgb": frame.rgb, "depth": frame.depth, "goal": BED}
    agent.reset(ep)
    p1, p2 = agent.probs(obs), agent.probs(obs)  # the same image twice: the LSTM state moved on
    assert not torch.allclose(p1, p2)
    agent.reset(ep)
    assert torch.allclose(agent.probs(obs), p1)
    runs = [[PPOAgentFactory(str(path), seed=3)() for _ in range(1)][0] for _ in range(2)]
    acts = []
    for a in runs:
        a.reset(ep)
        acts.append([a.act(obs) for _ in range(8)])
    assert acts[0] == acts[1]
    big = World(house, 48).observe(ep.start)  # another image size is resized to the policy's
    agent.reset(ep)
    assert agent.probs({"rgb": big.rgb, "depth": big.depth, "goal": BED}).shape == (4,)
    with pytest.raises(ValueError, match="goal"):
        agent.act({"rgb": frame.rgb, "depth": frame.depth})
    world.close()
