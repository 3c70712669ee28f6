"""Strong supervision: true Q targets from the robot's actions to success; strong and strong+VLV train."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from tests import chain_mdp as chain
from vlv.learn import load_value_function
from vlv.learn.datamodule import VideoQuadruples, make_loader
from vlv.learn.fit import build_learner, fit_learner
from vlv.learn.strong import StrongLearner, expected_strong_value, joint_loader, strong_q_targets

QUIET = {"enable_progress_bar": False, "accelerator": "cpu"}




def test_strong_targets_are_gamma_to_the_actions_to_success():
    n = torch.tensor([[[0.0, 1.0, 2.0, 5.0, math.inf]] * 3])          # (1, 3, 5) actions
    q = strong_q_targets(n, 0.5)
    assert torch.allclose(q[0, 0], torch.tensor([1.0, 0.5, 0.25, 0.03125, 0.0]))
    assert q.shape == (1, 3, 5)
    assert expected_strong_value(2, 0.5) == 0.25 and expected_strong_value(math.inf, 0.9) == 0.0


def test_actions_to_success_counts_the_turns(tmp_path):
    """In the two-room fixture the toilet's west edge is at x = 7.5 on the line y = 0.4: from x = 5 facing
    east it is 2.5 m away, 1.5 m beyond the success radius: 6 forward steps and no turn. Facing north it
    takes 3 turns more, facing west 6, and the oracle value function agrees."""
    from vlv.nav.oracle_values import OracleValueFunction
    from vlv.sim.fixtures import two_room_house
    from vlv.sim.optimal import actions_to_success
    from vlv.sim.world import World

    toilet = 4
    with World(two_room_house(), img_size=16) as w:
        assert actions_to_success(w.grid, 5.0, 0.4, 0.0, toilet) == 6
        assert actions_to_success(w.grid, 5.0, 0.4, math.pi / 2, toilet) == 9
        assert actions_to_success(w.grid, 5.0, 0.4, math.pi, toilet) == 12
        assert actions_to_success(w.grid, 7.0, 0.4, math.pi, toilet) == 0        # within 1 m already
        vf = OracleValueFunction(gamma=0.9)
        vf.bind(w)
        assert vf.steps_to_goal(5.0, 0.4, math.pi / 2, toilet) == 9


def _chain_with_distances(n: int = 40) -> VideoQuadruples:
    """Chain videos whose 'map' gives steps_next: state s is N-1-s actions from the goal."""
    base = chain.videos(n, seed=2)
    steps_next = []
    for f in base.frames:
        # recover each frame's state from the chain image (row s is lit)
        states = [int(np.nonzero(img.numpy().max(0).max(1) == 255)[0][0]) for img in f]
        sn = np.zeros((len(f), 3, 5), np.float32) + np.inf
        for t, s in enumerate(states):
            for a in range(3):
                sn[t, a, chain.GOAL_CLASS] = chain.N - 1 - chain.step(s, a)
        steps_next.append(sn)
    return VideoQuadruples([f.numpy() for f in base.frames], [a.numpy() for a in base.actions],
                           [r.numpy() for r in base.rewards], extra={"steps_next": steps_next})


def test_strong_learner_fits_true_q(tmp_path):
    torch.manual_seed(0)
    data = _chain_with_distances()
    learner = StrongLearner(image_size=8, width=4, gamma=0.9, lr=3e-3)
    fit_learner(learner, make_loader(data, 64, 150), tmp_path, 150, QUIET, logger=False, ckpt_every=150)
    vf = load_value_function(tmp_path)
    q = vf.q_values(torch.from_numpy(chain.all_images()))
    want = torch.from_numpy(chain.q_star(0.9)).float()
    assert (q[: chain.N - 1, :, chain.GOAL_CLASS] - want[: chain.N - 1]).abs().max() < 0.1
    assert q[:, :, 0].abs().max() < 0.1                               # unreachable class: value 0


def test_strong_vlv_trains_on_two_streams(tmp_path):
    strong = _chain_with_distances(10)
    vlv = chain.videos(10, seed=5)
    cfg = {"_target_": "vlv.learn.strong.StrongVLVLearner", "name": "strong_vlv", "width": 4,
           "vlv_weight": 0.5, "tau": 0.1}
    learner = build_learner(cfg, image_size=8)
    loader = joint_loader(make_loader(strong, 8, 5), make_loader(vlv, 8, 5))
    ckpt = fit_learner(learner, loader, tmp_path, 5, QUIET, logger=False)
    vf = load_value_function(ckpt)
    assert vf.name == "strong_vlv" and learner.global_step == 5
    with pytest.raises(ValueError, match="strong_vlv needs batches"):
        learner.training_step(next(iter(make_loader(vlv, 4, 1))), 0)
    with pytest.raises(ValueError, match="steps_next"):
        StrongLearner(image_size=8, width=4).training_step(next(iter(make_loader(vlv, 4, 1))), 0)
