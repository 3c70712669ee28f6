"""Behaviour cloning: demonstration segments, training on a tiny set, rollouts through act()."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tests import chain_mdp as chain
from vlv.learn.bc import IGNORE, BCLearner, BCSequences, bc_segments, load_bc_policy
from vlv.learn.datamodule import make_loader
from vlv.learn.fit import build_learner, fit_learner
from vlv.sim.classes import FORWARD, STOP
from vlv.sim.episodes import Episode

QUIET = {"enable_progress_bar": False, "accelerator": "cpu"}




def test_segments_end_at_reward_onsets():
    r = np.zeros((10, 5), np.float32)
    r[4:6, 0] = 1       # onset at 4 (frame 5 continues it: no new segment)
    r[9, 0] = 1         # a second onset
    r[0, 3] = 1         # rewarded from the first frame: nothing leads to it
    r[2, 1] = 1
    assert sorted(bc_segments(r, horizon=3)) == [(0, 2, 1), (1, 4, 0), (6, 9, 0)]
    with pytest.raises(ValueError, match="horizon"):
        bc_segments(r, 0)


def _chain_sequences(n: int, horizon: int = 6) -> BCSequences:
    data = chain.videos(n, seed=4)
    return BCSequences([f.numpy() for f in data.frames], [a.numpy() for a in data.actions],
                       [r.numpy() for r in data.rewards], horizon=horizon, with_stop=True)


def test_sequences_are_padded_and_end_with_stop():
    seqs = _chain_sequences(8)
    assert len(seqs) == 8                                  # every chain video ends with one onset
    item = seqs[0]
    assert item["frames"].shape == (7, 3, 8, 8) and item["frames"].dtype == torch.uint8
    labels = item["actions"]
    n = int((labels != IGNORE).sum())
    assert labels[n - 1] == STOP and (labels[n:] == IGNORE).all()
    assert int(item["goal"]) == chain.GOAL_CLASS


def test_bc_trains_and_rollouts_reach_the_goal(tmp_path):
    torch.manual_seed(0)
    seqs = _chain_sequences(40)
    cfg = {"_target_": "vlv.learn.bc.BCLearner", "name": "bc", "width": 4, "hidden": 32, "lr": 3e-3,
           "bc_horizon": 6}
    learner = build_learner(cfg, image_size=8)
    assert isinstance(learner, BCLearner)
    # 300 steps: at 120 the greedy first step from state 3 was on the edge between FORWARD and the
    # demonstrators' 20% of RIGHT, and fell either way with the installed packages' numerics
    ckpt = fit_learner(learner, make_loader(seqs, 16, 300), tmp_path, 300, QUIET, logger=False)
    assert ckpt.name == "bc.ckpt"
    policy = load_bc_policy(ckpt)
    policy.reset(Episode(0, 0, "train", (0.0, 0.0, 0.0), chain.GOAL_CLASS, 2.0, "easy"))
    assert policy.goal == chain.GOAL_CLASS                 # taken from the episode's target
    for start in range(chain.N - 1):
        policy.reset({"goal": chain.GOAL_CLASS})
        s, actions = start, []
        for _ in range(12):
            a = policy.act({"rgb": chain.image(s).transpose(1, 2, 0), "goal": chain.GOAL_CLASS})
            assert a in (0, 1, 2, 3)
            actions.append(a)
            if a == STOP:
                break
            s = chain.step(s, a)
        assert s == chain.N - 1, f"from {start}: actions {actions} ended in state {s}"
        assert actions[0] == FORWARD                       # the demonstrators' most common action
    with pytest.raises(ValueError, match="goal"):
        policy.reset()
        policy.act({"rgb": chain.image(0).transpose(1, 2, 0)})
    with pytest.raises(FileNotFoundError):
        load_bc_policy(tmp_path / "missing.ckpt")


def test_policy_for_evaluation_never_stops_and_samples_reproducibly(tmp_path) -> None:
    """moves_only masks STOP even when it is the most likely action; sampling repeats per episode."""
    from vlv.sim.classes import STOP

    torch.manual_seed(0)
    learner = BCLearner(width=8, hidden=16, image_size=32)
    with torch.no_grad():  # make STOP the argmax whatever the frame
        learner.net.out.bias[:] = torch.tensor([0.0, 0.0, 0.0, 50.0])
    ckpt = tmp_path / "bc.ckpt"

    def save() -> None:
        torch.save({"vlv_learner": "bc", "hyper_parameters": dict(learner.hparams),
                    "state_dict": learner.state_dict()}, ckpt)

    save()
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (32, 32, 3), dtype=np.uint8) for _ in range(12)]
    free = load_bc_policy(ckpt)
    free.reset({"goal": 1})
    assert free.act({"rgb": frames[0]}) == STOP
    greedy = load_bc_policy(ckpt, moves_only=True)
    greedy.reset({"goal": 1})
    assert all(greedy.act({"rgb": f}) != STOP for f in frames)

    class Ep:  # what the evaluation passes: an episode with a start pose, house and target
        start, house_seed, target = (1.0, 2.0, 0.0), 7, 1

    def rollout(seed: int) -> list[int]:
        p = load_bc_policy(ckpt, sample=True, moves_only=True, seed=seed)
        p.reset(Ep())
        return [p.act({"rgb": f}) for f in frames]

    with torch.no_grad():
        learner.net.out.bias[:] = torch.tensor([0.0, 0.0, 0.0, 0.0])
    save()
    a = rollout(3)
    assert a == rollout(3) and STOP not in a
    assert any(rollout(s) != a for s in (4, 5, 6))
