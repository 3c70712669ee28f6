"""BC+RL: the behaviour cloning checkpoint initialises the PPO policy's encoder and changes its behaviour."""

from __future__ import annotations

import math

import pytest
import torch
from torch.nn import functional as F

from tests import chain_mdp as chain
from vlv.learn.bc import BCSequences
from vlv.learn.datamodule import make_loader
from vlv.learn.fit import build_learner, fit_learner
from vlv.rl.agent import PPOAgent
from vlv.rl.bc_init import init_from_bc, load_bc_state
from vlv.rl.envs import make_vec_env
from vlv.rl.ppo import build_model
from vlv.sim.agent import Pose
from vlv.sim.classes import NUM_CLASSES
from vlv.sim.episodes import make_episode
from vlv.sim.fixtures import two_room_house
from vlv.sim.world import World

SIZE = 16
POLICY = {
    "sensors": "rgb",
    "rgb_encoder": "resnet",
    "rgb_arch": "small",
    "rgb_width": 8,
    "rgb_layers": 3,
    "cnn_dim": 32,
    "features_dim": 32,
    "lstm_hidden": 32,
    "pretrained_path": None,
    "lr": 1e-3,
    "n_steps": 8,
    "n_minibatches": 2,
    "n_epochs": 1,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.01,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
    "device": "cpu",
}




def _bc_checkpoint(out, rnn: str = "gru"):
    """A real BC checkpoint (BCLearner trained a few steps by fit_learner on chain demonstrations)."""
    torch.manual_seed(7)
    data = chain.videos(8, seed=4)
    seqs = BCSequences(
        [f.numpy() for f in data.frames],
        [a.numpy() for a in data.actions],
        [r.numpy() for r in data.rewards],
        horizon=6,
        with_stop=True,
    )
    learner = build_learner(
        {"_target_": "vlv.learn.bc.BCLearner", "name": "bc", "arch": "small", "width": 8, "hidden": 32,
         "lr": 3e-3, "bc_horizon": 6, "rnn": rnn},
        image_size=SIZE,
    )
    return fit_learner(
        learner,
        make_loader(seqs, 8, 4),
        out,
        4,
        {"enable_progress_bar": False, "accelerator": "cpu"},
        logger=False,
    )


@pytest.fixture(scope="module")
def bc_ckpt(tmp_path_factory):
    """The paper's plain BC (GRU core)."""
    return _bc_checkpoint(tmp_path_factory.mktemp("bc"))


@pytest.fixture(scope="module")
def bc_lstm_ckpt(tmp_path_factory):
    """BC with RecurrentPPO's cell, as the BC + RL rows train it."""
    return _bc_checkpoint(tmp_path_factory.mktemp("bc_lstm"), "lstm")


@pytest.fixture
def setup():
    house = two_room_house()
    world = World(house, SIZE)
    ep = make_episode(
        0, 0, "train", Pose(3.4, 3.0, math.pi / 2), 0, world.grid.distance_to_class(3.4, 3.0, 0)
    )
    frame = world.observe(ep.start)
    world.close()
    venv = make_vec_env(
        {"houses": [house], "episodes": [ep], "img_size": SIZE, "max_steps": 8, "allow_stop": False}
    )
    yield venv, ep, {"rgb": frame.rgb, "depth": frame.depth, "goal": 0}
    venv.close()


def test_bc_init_copies_the_encoder_and_changes_the_policy(bc_ckpt, setup):
    venv, ep, obs = setup
    model = build_model(POLICY, venv, 64, seed=0)
    agent = PPOAgent(model, deterministic=True)
    agent.reset(ep)
    before = agent.probs(obs)
    lstm_before = {k: v.clone() for k, v in model.policy.lstm_actor.state_dict().items()}
    info = init_from_bc(model, bc_ckpt)
    assert info["tensors"] > 20 and "lstm_actor" in info["reinitialised"]

    state, hp, _ = load_bc_state(bc_ckpt)
    ext = model.policy.features_extractor
    for k, v in ext.rgb.trunk.state_dict().items():
        assert torch.equal(v, state[f"net.trunk.{k}"]), k
    assert torch.equal(ext.fuse[0].weight, state["net.embed.0.weight"])
    for k, v in model.policy.lstm_actor.state_dict().items():
        assert torch.equal(v, lstm_before[k]), f"the recurrent cell is re-initialised, not copied ({k})"

    # known answer: the policy's features are the BC net's embedding of the same frame and goal
    from vlv.learn.bc import BCLearner
    from vlv.learn.nets import to_float

    bc = BCLearner(**{**hp, "pretrained_path": None})
    bc.load_state_dict(state)
    bc.eval()
    model.policy.set_training_mode(False)
    x = torch.from_numpy(obs["rgb"]).permute(2, 0, 1)[None]
    with torch.no_grad():
        f = bc.net.pool(bc.net.trunk(to_float(x))).flatten(1)
        want = bc.net.embed(torch.cat([f, F.one_hot(torch.tensor([0]), NUM_CLASSES).float()], 1))
        t, _ = model.policy.obs_to_tensor(agent._obs(obs))
        got = ext(_pre(model, t))
    assert torch.allclose(got, want, atol=1e-5)

    agent.reset(ep)
    after = agent.probs(obs)
    assert not torch.allclose(before, after, atol=1e-4)  # the starting policy now acts differently


def _pre(model, t):
    from stable_baselines3.common.preprocessing import preprocess_obs

    return preprocess_obs(t, model.policy.observation_space, normalize_images=True)


def test_bc_init_rejects_what_does_not_fit(bc_ckpt, setup, tmp_path):
    venv, _, _ = setup
    with pytest.raises(ValueError, match="sensors=rgb"):
        init_from_bc(build_model({**POLICY, "sensors": "rgbd"}, venv, 64), bc_ckpt)
    with pytest.raises(ValueError, match="shape"):
        init_from_bc(build_model({**POLICY, "rgb_width": 16}, venv, 64), bc_ckpt)
    with pytest.raises(ValueError, match="rgb_layers"):
        init_from_bc(build_model({**POLICY, "rgb_layers": 2}, venv, 64), bc_ckpt)
    with pytest.raises(FileNotFoundError, match="bc.ckpt"):
        init_from_bc(build_model(POLICY, venv, 64), tmp_path)
    torch.save({"state_dict": {}}, tmp_path / "other.ckpt")
    with pytest.raises(ValueError, match="not a behaviour cloning checkpoint"):
        init_from_bc(build_model(POLICY, venv, 64), tmp_path / "other.ckpt")


def test_bc_init_with_an_lstm_core_starts_from_the_whole_bc_policy(bc_lstm_ckpt, setup):
    """With the LSTM core the encoder, the recurrent core and the move-action head carry over, so the RL
    policy's first action distribution is the BC policy's over its three move actions (known answer);
    only the value head starts fresh, and the STOP logit is dropped, both recorded."""
    venv, ep, obs = setup
    model = build_model(POLICY, venv, 64, seed=0)
    info = init_from_bc(model, bc_lstm_ckpt)
    assert info["carried"][:2] == ["encoder", "lstm_actor"] and "action_net" in info["carried"]
    assert info["reinitialised"] == ["bc_stop_logit", "value_net"]
    state, hp, _ = load_bc_state(bc_lstm_ckpt)
    assert hp["rnn"] == "lstm"
    for k, v in model.policy.lstm_actor.state_dict().items():
        assert torch.equal(v, state[f"net.core.{k}"]), k
    assert torch.equal(model.policy.action_net.weight, state["net.out.weight"][:3])

    from vlv.learn.bc import BCLearner, BCPolicy

    bc = BCLearner(**{**hp, "pretrained_path": None})
    bc.load_state_dict(state)
    want = BCPolicy(bc)
    want.reset(ep)
    x = torch.from_numpy(obs["rgb"]).permute(2, 0, 1)[None, None]
    with torch.no_grad():
        logits, _ = bc.net(x, torch.tensor([0]))
    agent = PPOAgent(model, deterministic=True)
    agent.reset(ep)
    got = agent.probs(obs)
    assert torch.allclose(got.flatten(), logits[0, -1, :3].softmax(-1), atol=1e-5)
