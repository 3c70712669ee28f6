"""The hierarchical agent in the two-room fixture: oracle components, exploration and goal reaching."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from tests.conftest import nav
from vlv.evaluate.loop import run_episode
from vlv.nav.agents import HierarchicalAgent
from vlv.nav.oracle_values import OracleValueFunction, TrueDetector
from vlv.sim.agent import Pose
from vlv.sim.episodes import make_episode
from vlv.sim.fixtures import two_room_house
from vlv.sim.world import World

TOILET, BED, TABLE, CHAIR = 4, 0, 3, 1


@pytest.fixture(scope="module")
def world():
    with World(two_room_house(), img_size=48) as w:
        yield w


def episode(world, x: float, y: float, yaw: float, c: int):
    return make_episode(0, 0, "test", Pose(x, y, yaw), c, world.grid.distance_to_class(x, y, c))


def test_oracle_value_known_answers(world) -> None:
    v = OracleValueFunction(gamma=0.99)
    v.bind(world)
    imgs = torch.zeros((3, 3, 48, 48), dtype=torch.uint8)
    # (6.0, 0.4): the toilet's west edge is 1.5 m east, so 2 forward steps beyond the 1 m radius
    poses = np.array([[6.0, 0.4, 0.0], [6.0, 0.4, math.pi], [6.0, 0.4, math.pi / 2]])
    vals = v.values(imgs, torch.full((3,), TOILET), poses=poses).numpy()
    assert vals[0] == pytest.approx(0.99**2)
    assert vals[1] == pytest.approx(0.99 ** (2 + 6))  # facing away: a half turn first
    assert vals[0] > vals[2] > vals[1]
    with pytest.raises(ValueError, match="poses"):
        v.values(imgs, torch.full((3,), TOILET))


def test_true_detector_reads_segmentation(world) -> None:
    frame = world.observe(Pose(6.3, 0.4, 0.0))  # facing the toilet from 1.2 m
    det = TrueDetector()
    out = det.detect(frame.rgb[None], seg=frame.seg[None])
    assert out.scores.shape == (1, 5)
    assert out.scores[0, TOILET] > 0.5 and out.scores[0, BED] == 0.0
    masks = [m for c, s, m in out.masks[0] if c == TOILET]
    assert masks and np.all(frame.seg[masks[0]] == 1 + TOILET)
    back = world.observe(Pose(6.3, 0.4, math.pi))
    assert det.scores(back.rgb[None], seg=back.seg[None])[0, TOILET] == 0.0


def test_oracle_values_reach_goal_with_high_spl(world) -> None:
    agent = HierarchicalAgent(OracleValueFunction(), TrueDetector(), nav(l1=1, l2=1, l3=1))
    eps = [
        episode(world, 1.0, 1.0, 0.0, TOILET),
        episode(world, 6.5, 1.5, math.pi, BED),
        episode(world, 1.0, 1.5, -1.0, TABLE),
    ]
    res = [run_episode(agent, world, e, i, stop="oracle", max_steps=200) for i, e in enumerate(eps)]
    assert all(r.oracle_stop["success"] == 1.0 for r in res)
    spl = np.mean([r.oracle_stop["spl"] for r in res])
    assert spl >= 0.6
    # the same episodes without the value function (Topological Exploration) are far less efficient
    te = HierarchicalAgent(None, None, nav(l1=0, l2=0, l3=1))
    te_spl = np.mean(
        [
            run_episode(te, world, e, i, stop="oracle", max_steps=120).oracle_stop["spl"]
            for i, e in enumerate(eps)
        ]
    )
    assert spl > te_spl + 0.2, (spl, te_spl)
    # it scanned 12 views per reasoning node and recorded the chosen goals
    assert all(n.values.shape == (12,) for n in agent.nodes) and agent.chosen


def test_topological_exploration_covers_the_house(world) -> None:
    agent = HierarchicalAgent(None, None, nav(l1=0, l2=0, l3=1))
    e = episode(world, 1.0, 1.0, 0.0, TOILET)
    g = world.grid
    ii, jj = np.nonzero(g.navigable)
    xs, ys = g.origin[0] + (jj + 0.5) * g.resolution, g.origin[1] + (ii + 0.5) * g.resolution

    def coverage(max_steps: int) -> float:
        run_episode(agent, world, e, 0, stop="oracle", max_steps=max_steps)
        mi, mj = agent.map.world_to_cell(xs, ys)
        return float(agent.map.explored[mi, mj].mean())

    first_scan = coverage(12)  # the 12 views of the start node only
    explored = coverage(300)
    assert len(agent.nodes) >= 4
    assert explored >= 0.75 and explored > first_scan + 0.3


def test_pictures(world, tmp_path) -> None:
    from vlv.nav.viz import plot_panorama, plot_trajectory, plot_value_map, value_map

    agent = HierarchicalAgent(
        OracleValueFunction(), TrueDetector(), nav(l1=1, l2=1, l3=1), keep_images=True
    )
    run_episode(agent, world, episode(world, 5.0, 1.0, 0.0, TOILET), stop="oracle", max_steps=40)
    assert plot_trajectory(world, agent, TOILET, tmp_path / "traj.png").stat().st_size > 0
    assert plot_panorama(agent.nodes[0], TOILET, tmp_path / "pano.png").stat().st_size > 0
    vf = OracleValueFunction()
    vf.bind(world)
    pts, vals = value_map(world, vf, spacing=1.0, yaws=4)
    assert vals.shape == (len(pts), 5) and np.all((vals >= 0) & (vals <= 1))
    # the perfect value is highest near the toilet (east room, south wall)
    near = np.hypot(pts[:, 0] - 7.5, pts[:, 1] - 0.5) < 1.5
    assert vals[near, TOILET].min() > vals[~near, TOILET].mean()
    assert plot_value_map(world, pts, vals, tmp_path / "values.png").stat().st_size > 0


class LeftViewBrightness:
    """A 4-view value function with a known answer: the mean of the stack's second (left) view."""

    views = 4

    def values(self, images: torch.Tensor, classes: torch.Tensor) -> torch.Tensor:
        assert images.shape[1] == 12 and images.dtype == torch.uint8
        return images[:, 3:6].float().mean(dim=(1, 2, 3)) / 255.0


def test_value_batch_assembles_front_left_back_right() -> None:
    from vlv.nav.agents import value_batch

    rgbs = np.stack([np.full((8, 8, 3), 10 * k, dtype=np.uint8) for k in range(12)])  # view k has value 10k
    out = value_batch(LeftViewBrightness(), rgbs, 0, np.zeros((12, 3)))
    # direction k's left view is view k + 3 (90 degrees counter-clockwise), modulo 12
    assert np.allclose(out * 255.0, [10 * ((k + 3) % 12) for k in range(12)])


def test_step_stop_agent_stops_near_the_target(world) -> None:
    from vlv.nav.agents import StepStopAgent
    from vlv.nav.stopping import StopCriterion
    from vlv.sim.classes import FORWARD

    class Forward:
        def reset(self, episode, world=None) -> None:
            pass

        def act(self, obs) -> int:
            return FORWARD

    agent = StepStopAgent(Forward(), TrueDetector(), StopCriterion({"toilet": 1.2}, tau=0.75))
    r = run_episode(agent, world, episode(world, 5.0, 0.4, 0.0, TOILET), stop="both", max_steps=40)
    assert r.policy_stop["success"] == 1.0 and r.policy_stop["failure_mode"] == "success"
    assert len(agent.probes) >= r.policy_stop["steps"]
    assert r.policy_stop["path_length"] == pytest.approx(r.oracle_stop["path_length"], abs=0.5)
