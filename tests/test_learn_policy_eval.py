"""TD(0) and Monte Carlo recover the behaviour policy's values on the chain MDP (not the optimal ones)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tests import chain_mdp as chain
from vlv.labels.rewards import mc_returns
from vlv.learn import load_value_function
from vlv.learn.datamodule import VideoQuadruples, make_loader, with_returns
from vlv.learn.fit import fit_learner
from vlv.learn.policy_eval import MCLearner, TD0Learner

QUIET = {"enable_progress_bar": False, "accelerator": "cpu"}
GAMMA = 0.9




def test_mc_returns_use_the_clipped_backup():
    r = np.zeros((6, 5), np.float32)
    r[3, 2] = 1.0          # class 2 rewarded at frame 3
    r[4:, 4] = 1.0         # class 4 rewarded at frames 4 and 5 (stays in view)
    g = mc_returns(r, 0.5)
    assert g.shape == (5, 5)
    assert np.allclose(g[:, 2], [0.25, 0.5, 1.0, 0.0, 0.0])   # gamma^(k-1), nothing after the video
    assert np.allclose(g[:, 4], [0.125, 0.25, 0.5, 1.0, 1.0]) # 1 + gamma*1 clips to 1
    assert np.allclose(g[:, [0, 1, 3]], 0.0)
    with pytest.raises(ValueError, match="rewards must be"):
        mc_returns(np.zeros(4), 0.5)


def test_with_returns_matches_video_quadruples():
    data = chain.videos(5, seed=3, gamma=GAMMA)
    wrapped = with_returns(chain.videos(5, seed=3), GAMMA)
    for j in range(len(data)):
        assert torch.allclose(wrapped[j]["return"], data[j]["return"])


@pytest.mark.parametrize("cls", [TD0Learner, MCLearner])
def test_policy_evaluation_recovers_behaviour_values(cls, tmp_path):
    torch.manual_seed(0)
    data: VideoQuadruples = chain.videos(60, seed=0, gamma=GAMMA)
    learner = cls(image_size=8, width=4, gamma=GAMMA, lr=3e-3, tau=0.3)
    steps = 250
    fit_learner(learner, make_loader(data, 64, steps, seed=0), tmp_path, steps, QUIET, logger=False)
    vf = load_value_function(tmp_path / "value.ckpt")
    v = vf.values(torch.from_numpy(chain.all_images()), torch.full((chain.N,), chain.GOAL_CLASS)).numpy()
    v = v[: chain.N - 1]                                   # no transitions leave the goal
    want = chain.v_behaviour(GAMMA)
    assert np.abs(v - want).max() < 0.08, f"{cls.__name__}: {v} vs behaviour {want}"
    # ... which is clearly below the optimal value far from the goal
    assert chain.q_star(GAMMA).max(1)[0] - v[0] > 0.15
    assert vf.learner.net.n_actions == 1                  # action-agnostic: a state-value net
