"""The branching environment: its videos, and Q-learning reaching G_near where TD(0) and MC do not."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vlv.learn.branching import compare_branching, make_videos, video_counts
from vlv.learn.branching_world import EAST, BranchingWorld
from vlv.sim.classes import FORWARD, LEFT, RIGHT


def test_world_dynamics_and_views():
    w = BranchingWorld(far=6, image_size=14)
    b = (*w.branch, EAST)
    assert w.step(b, FORWARD) == b                                 # a wall east of B
    assert w.step(b, LEFT) == (*w.branch, 0) and w.step(b, RIGHT) == (*w.branch, 2)
    # every (cell, heading) looks different: the learners never face aliased states
    states = [(x, y, h) for y in range(w.h) for x in range(w.w) if w.free[y, x] for h in range(4)]
    views = {w.render(s).tobytes() for s in states}
    assert len(views) == len(states)
    assert w.render(b).shape == (3, 14, 14) and w.render(b).dtype == np.uint8


def test_videos_follow_their_routes_and_the_mix():
    w = BranchingWorld(far=6, image_size=14)
    rng = np.random.default_rng(0)
    for kind, goal in (("T1", "near"), ("T2", "far"), ("T3", "near")):
        steps = w.video(kind, rng)
        assert w.goal_at(steps[-1][0]) == goal and all(w.goal_at(s) is None for s, _ in steps[:-1])
        for (s, a), (s2, _) in zip(steps[:-1], steps[1:], strict=True):
            assert w.step(s, a) == s2                               # the labels are the true actions
    t1, t3 = len(w.video("T1", rng)), len(w.video("T3", rng))
    assert t1 > t3 + 10                                             # T1 is the long way to G_near
    assert video_counts(200, [0.5, 0.495, 0.005]) == {"T1": 100, "T2": 99, "T3": 1}
    assert video_counts(10, [0.5, 0.495, 0.005])["T3"] == 1        # at least one optimal video
    data, counts = make_videos(w, {"videos": 20, "mix": [0.5, 0.45, 0.05], "look_prob": 0.0, "seed": 0,
                                   "gamma": 0.9})
    assert sum(counts.values()) == 20 and len(data) > 0
    assert data[0]["obs"].shape == (3, 14, 14) and "return" in data[0]


@pytest.mark.slow
def test_q_learning_reaches_near_goal_more_often_than_policy_evaluation(tmp_path):
    cfg = {
        "model": {"name": "dqn", "arch": "small", "width": 4, "lr": 3e-3, "gamma": 0.9, "tau": 0.1,
                  "steps": 400, "batch_size": 64, "num_workers": 0},
        # 100 videos: 50 T1, 49 T2 and a single T3 (1 %; the experiment config keeps 0.5 % of 200)
        "branching": {"videos": 100, "far": 14, "image_size": 14, "look_prob": 0.0, "rollouts": 8,
                      "max_steps": 60, "seed": 0},
        "trainer": {"enable_progress_bar": False},
    }
    metrics = compare_branching(cfg, tmp_path)
    near = {k: m["reach_near"] for k, m in metrics.items()}
    assert near["dqn"] > near["td0"] and near["dqn"] > near["mc"], metrics
    assert near["dqn"] >= 0.5, metrics
    assert (tmp_path / "branching.png").stat().st_size > 1000
    saved = json.loads((tmp_path / "branching_metrics.json").read_text())
    assert set(saved) == {"dqn", "td0", "mc"} and saved["dqn"]["videos"]["T3"] == 1
