"""Oracle Stop, Policy Stop and calibration outcomes worked by hand from written trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from vlv.evaluate.outcomes import (
    STUCK_WINDOW,
    Trajectory,
    is_stuck,
    oracle_outcome,
    policy_outcome,
    spl_by_threshold,
)
from vlv.nav.interface import Agent


def walk(n: int, step: float = 0.25) -> list[tuple[float, float]]:
    """Positions of a straight walk: the start and `n` moves of `step` metres."""
    return [(i * step, 0.0) for i in range(n + 1)]


def test_oracle_stop_scores_the_first_arrival():
    # reached after 8 moves and 2.0 m; the episode went on to 20 moves and 5.0 m (for Policy Stop)
    t = Trajectory(shortest=1.5, moves=20, actions=20, path=5.0, positions=walk(20), reached_at=(8, 2.0))
    o = oracle_outcome(t)
    assert o == {
        "success": 1.0,
        "spl": pytest.approx(1.5 / 2.0),
        "path_length": 2.0,
        "steps": 8,
        "failure_mode": "success",
    }


def test_oracle_stop_failures_are_stuck_or_out_of_steps():
    moving = Trajectory(shortest=2.0, moves=60, path=15.0, positions=walk(60))
    assert oracle_outcome(moving) == {
        "success": 0.0,
        "spl": 0.0,
        "path_length": 15.0,
        "steps": 60,
        "failure_mode": "out_of_steps",
    }
    # 10 moves out, then 60 steps without leaving a 0.3 m patch: stuck
    pinned = walk(10) + [(2.5 + 0.1 * (i % 3), 0.0) for i in range(60)]
    assert is_stuck(pinned)
    assert (
        oracle_outcome(Trajectory(shortest=2.0, moves=70, path=8.0, positions=pinned))["failure_mode"]
        == "stuck"
    )
    assert not is_stuck(pinned[: STUCK_WINDOW - 1])  # too short to tell


def test_policy_stop_scores_the_honoured_stop():
    # STOP as the 12th action, within 1 m, after 3.0 m (shortest 2.4): SPL 0.8
    good = Trajectory(
        shortest=2.4, moves=30, actions=12, path=6.0, positions=walk(30), stop_at=(12, 3.0, True)
    )
    assert policy_outcome(good) == {
        "success": 1.0,
        "spl": pytest.approx(0.8),
        "path_length": 3.0,
        "steps": 12,
        "failure_mode": "success",
    }
    wrong = Trajectory(
        shortest=2.4, moves=30, actions=12, path=6.0, positions=walk(30), stop_at=(12, 3.0, False)
    )
    assert policy_outcome(wrong) == {
        "success": 0.0,
        "spl": 0.0,
        "path_length": 3.0,
        "steps": 12,
        "failure_mode": "stopped_wrong",
    }
    never = Trajectory(
        shortest=2.4, moves=500, actions=500, path=40.0, positions=walk(500), reached_at=(40, 9.0)
    )
    assert policy_outcome(never) == {
        "success": 0.0,
        "spl": 0.0,
        "path_length": 40.0,
        "steps": 500,
        "failure_mode": "out_of_steps",
    }
    assert oracle_outcome(never)["success"] == 1.0  # the same trajectory under Oracle Stop


def test_calibration_spl_for_each_threshold():
    # checks at steps 3 (proxy 2.0, 1.0 m walked, not there) and 6 (proxy 0.9, 1.5 m, within 1 m)
    probes = [(3, 2.0, 1.0, False), (6, 0.9, 1.5, True)]
    out = spl_by_threshold(probes, shortest=1.2, d_grid=np.array([0.5, 1.0, 2.5]))
    # d=0.5 never fires; d=1.0 fires at step 6 (1.2/1.5); d=2.5 fires at step 3, not within 1 m
    np.testing.assert_allclose(out, [0.0, 0.8, 0.0])


def test_agents_satisfy_the_protocol():
    class Turner:
        def reset(self, episode, world=None):
            pass

        def act(self, obs):
            return 1

    class NoAct:
        def reset(self, episode, world=None):
            pass

    assert isinstance(Turner(), Agent)
    assert not isinstance(NoAct(), Agent)


def test_every_navigation_method_is_an_agent():
    from vlv.learn.bc import BCPolicy
    from vlv.nav.agents import HierarchicalAgent, StepStopAgent
    from vlv.rl.agent import PPOAgent

    for cls in (HierarchicalAgent, StepStopAgent, BCPolicy, PPOAgent):
        assert issubclass(cls, Agent), cls
