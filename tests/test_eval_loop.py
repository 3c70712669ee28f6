"""The evaluation loop: hand-worked scripted episodes, both stop settings in one run, parallel == serial."""

from __future__ import annotations

import json
import math
from functools import partial

import pytest

from tests.conftest import nav
from vlv.evaluate import HouseWorlds, evaluate
from vlv.evaluate.calibrate import calibrate_stop
from vlv.evaluate.loop import run_episode
from vlv.nav.agents import HierarchicalAgent
from vlv.nav.oracle_values import OracleValueFunction, TrueDetector
from vlv.sim.agent import Pose
from vlv.sim.classes import FORWARD, LEFT, STOP
from vlv.sim.episodes import make_episode
from vlv.sim.fixtures import two_room_house
from vlv.sim.world import World

TOILET, BED, TABLE = 4, 0, 3


class ScriptedAgent:
    """Plays a fixed action list, then turns in place: a real, trivially simple agent."""

    def __init__(self, actions: list[int]) -> None:
        self.actions = actions

    def reset(self, episode, world=None) -> None:
        self.queue = list(self.actions)

    def act(self, obs) -> int:
        return self.queue.pop(0) if self.queue else LEFT


@pytest.fixture(scope="module")
def world():
    with World(two_room_house(), img_size=48) as w:
        yield w


def toilet_episode(world, x: float = 5.0):
    # on the line y = 0.4 facing east: the toilet's west edge is at x = 7.5 (fixture docstring)
    return make_episode(0, 0, "test", Pose(x, 0.4, 0.0), TOILET, world.grid.distance_to_class(x, 0.4, TOILET))


def test_scripted_episodes_hand_worked(world) -> None:
    ep = toilet_episode(world)
    # the paper's reference l is the start's geodesic distance to the toilet itself, 2.5 m
    assert ep.start_distance == pytest.approx(2.5, abs=0.06) and ep.shortest_path == ep.start_distance
    l = ep.start_distance
    # straight to the goal (1.5 m brings it within the 1 m radius), then STOP: SPL = l / max(1.5, l) = 1
    r = run_episode(ScriptedAgent([FORWARD] * 6 + [STOP]), world, ep, stop="both", max_steps=50)
    assert r.oracle_stop["success"] == 1.0 and r.oracle_stop["path_length"] == pytest.approx(1.5)
    assert r.oracle_stop["spl"] == pytest.approx(1.0)
    assert r.policy_stop["success"] == 1.0 and r.policy_stop["steps"] == 7
    # a detour: 3 steps, turn around, 3 steps back, turn around, then 6 steps: 3.0 m walked
    detour = [FORWARD] * 3 + [LEFT] * 6 + [FORWARD] * 3 + [LEFT] * 6 + [FORWARD] * 6 + [STOP]
    r = run_episode(ScriptedAgent(detour), world, ep, stop="both", max_steps=50)
    assert r.oracle_stop["path_length"] == pytest.approx(3.0)
    assert r.oracle_stop["spl"] == pytest.approx(l / 3.0)
    assert r.policy_stop["spl"] == pytest.approx(l / 3.0)
    # the stricter reference (less the success radius, 1.5 m here) scores the same walk 1.5 / 3.0
    r = run_episode(ScriptedAgent(detour), world, ep, stop="both", max_steps=50,
                    spl_reference="success_boundary")
    assert r.oracle_stop["spl"] == pytest.approx((l - 1.0) / 3.0)
    with pytest.raises(ValueError, match="spl_reference"):
        run_episode(ScriptedAgent(detour), world, ep, stop="both", max_steps=50, spl_reference="start")
    # stopping too early fails Policy Stop; the same run keeps going for Oracle Stop
    r = run_episode(
        ScriptedAgent([FORWARD] * 2 + [STOP] + [FORWARD] * 4), world, ep, stop="both", max_steps=50
    )
    assert r.policy_stop["success"] == 0.0 and r.policy_stop["failure_mode"] == "stopped_wrong"
    assert r.policy_stop["path_length"] == pytest.approx(0.5)
    assert r.oracle_stop["success"] == 1.0 and r.oracle_stop["path_length"] == pytest.approx(1.5)
    # never arriving: out of steps (turning in place counts as stuck)
    r = run_episode(ScriptedAgent([]), world, ep, stop="both", max_steps=60)
    assert r.oracle_stop["success"] == 0.0 and r.oracle_stop["failure_mode"] == "stuck"
    assert r.policy_stop["failure_mode"] == "stuck" and r.steps == 60


def test_both_equals_separate_runs(world) -> None:
    agent = HierarchicalAgent(
        OracleValueFunction(), TrueDetector(), nav(l1=1, l2=1, l3=1), {"thresholds": 1.5}
    )
    ep = make_episode(
        0, 0, "test", Pose(1.0, 1.0, 0.0), TOILET, world.grid.distance_to_class(1.0, 1.0, TOILET)
    )
    both = run_episode(agent, world, ep, stop="both", max_steps=150)
    oracle = run_episode(agent, world, ep, stop="oracle", max_steps=150)
    policy = run_episode(agent, world, ep, stop="policy", max_steps=150)
    assert both.oracle_stop == oracle.oracle_stop
    assert both.policy_stop == policy.policy_stop
    assert both.oracle_stop["success"] == 1.0


def _episodes(world) -> list:
    starts = [
        (1.0, 1.0, 0.0, TOILET),
        (6.5, 1.5, math.pi, BED),
        (1.0, 1.5, -1.0, TABLE),
        (2.5, 2.0, 0.5, TOILET),
    ]
    return [
        make_episode(0, 0, "test", Pose(x, y, t), c, world.grid.distance_to_class(x, y, c))
        for x, y, t, c in starts
    ]


def test_parallel_equals_serial_and_metrics_file(world, tmp_path) -> None:
    eps = _episodes(world)
    factory = partial(
        HierarchicalAgent,
        OracleValueFunction(),
        TrueDetector(),
        nav(l1=1, l2=1, l3=1),
        {"thresholds": 1.0},
    )
    worlds = HouseWorlds(img_size=48, houses={0: two_room_house()})
    serial = evaluate(
        factory, eps, worlds, workers=1, out_dir=tmp_path / "serial", max_steps=80, bootstrap=200
    )
    parallel = evaluate(
        factory, eps, worlds, workers=2, out_dir=tmp_path / "par", max_steps=80, bootstrap=200
    )
    serial.pop("provenance"), parallel.pop("provenance")  # where and when: differs by the time written
    assert serial == parallel
    on_disk = json.loads((tmp_path / "par" / "metrics.json").read_text())
    assert on_disk["summary"] == parallel["summary"]
    assert set(on_disk["summary"]["oracle_stop"]) == {"spl", "spl_ci90", "success", "success_ci90"}
    assert [r["episode"] for r in on_disk["per_episode"]] == [0, 1, 2, 3]
    assert on_disk["per_episode"][0]["class"] == "toilet"
    assert on_disk["provenance"]["cpu"] and on_disk["provenance"]["torch"]  # where it was made


def test_calibrate_stop_returns_a_grid_value_per_class(world, tmp_path) -> None:
    eps = [
        make_episode(
            0, 0, "test", Pose(5.0, 1.0, 0.0), TOILET, world.grid.distance_to_class(5.0, 1.0, TOILET)
        ),
        _episodes(world)[1],
    ]
    factory = partial(
        HierarchicalAgent,
        OracleValueFunction(),
        TrueDetector(),
        nav(l1=1, l2=1, l3=1),
        {"thresholds": 1.0},
    )
    grid = [0.5, 1.0, 1.5, 2.0]
    d = calibrate_stop(
        factory,
        eps,
        HouseWorlds(img_size=48, houses={0: two_room_house()}),
        grid,
        max_steps=80,
        out_path=tmp_path / "stop.json",
    )
    assert set(d) == {"bed", "chair", "couch", "dining_table", "toilet"}
    assert d["toilet"] in grid and d["bed"] in grid
    saved = json.loads((tmp_path / "stop.json").read_text())
    assert saved["thresholds"] == d
    table = saved["spl"]["toilet"]
    assert len(table) == len(grid) and all(0.0 <= v <= 1.0 for v in table)
    assert d["toilet"] == grid[table.index(max(table))]  # the SPL-maximising threshold (ties: smaller)


def test_behaviour_cloning_policy_runs_with_the_step_stop(world, tmp_path) -> None:
    import torch

    from vlv.learn.bc import BCLearner
    from vlv.nav.agents import StepStopAgent
    from vlv.nav.factory import StepPolicyFactory

    torch.manual_seed(0)
    learner = BCLearner(width=8, hidden=16, image_size=48)  # untrained: the plumbing is under test
    torch.save(
        {"vlv_learner": "bc", "hyper_parameters": dict(learner.hparams), "state_dict": learner.state_dict()},
        tmp_path / "bc.ckpt",
    )
    agent = StepPolicyFactory(str(tmp_path), "bc", "true", {"toilet": 1.2})()
    assert isinstance(agent, StepStopAgent)
    r = run_episode(agent, world, toilet_episode(world, 6.0), stop="both", max_steps=30)
    assert r.policy_stop is not None and r.oracle_stop is not None
    assert len(agent.probes) >= r.policy_stop["steps"]  # the criterion was checked at every step
    alone = StepPolicyFactory(str(tmp_path), "bc", None, None)()  # Oracle Stop only: the policy alone
    assert not isinstance(alone, StepStopAgent)
