"""The branching environment: its videos, and Q-learning reaching G_near where TD(0) and MC do not."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from tests.conftest import compose_cfg
from vlv.compare.collect import Run
from vlv.compare.tables import branching_table
from vlv.sim.classes import FORWARD, LEFT, RIGHT
from vlv.studies.branching.experiment import (
    _opts,
    compare_branching,
    interaction,
    make_videos,
    plot_sweep,
    pseudo_label,
    run_branching,
    train_branching_inverse,
    video_counts,
    with_learner,
)
from vlv.studies.branching.world import EAST, BranchingWorld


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


def test_interaction_is_true_dynamics_and_psi_labels_the_videos():
    w = BranchingWorld(far=6, image_size=14)
    eps = interaction(w, 3, 10, np.random.default_rng(0))
    assert all(len(f) == len(a) + 1 == 11 for f, a in eps)
    opts = _opts({"branching": {"videos": 10, "image_size": 14, "seed": 0,
                                "inverse": {"episodes": 40, "length": 20, "steps": 200}}})
    psi, metrics = train_branching_inverse(w, opts)
    # the world is deterministic and every (cell, heading) looks different: each move is recoverable
    # from its two frames, so psi must be near perfect on held-out episodes
    assert metrics["val_acc"] >= 0.95 and metrics["val_pairs"] == 8 * 20, metrics
    data, _ = make_videos(w, {**opts, "gamma": 0.99})
    true = [a.clone() for a in data.actions]
    acc = pseudo_label(data, psi)
    same = sum(int((a == t).sum()) for a, t in zip(data.actions, true, strict=True))
    assert acc == same / sum(len(t) for t in true) and acc >= 0.95
    with pytest.raises(ValueError, match="branching.actions"):
        _opts({"branching": {"actions": "noisy"}})
    assert _opts({"branching": {"actions": True}})["actions"] == "true"   # YAML's bare true


def _run(learner: str, seed: int, near: float, actions: str) -> Run:
    return Run(path=Path(f"/r/{learner}{seed}{actions}"), experiment="branching",
               ablation="none", seed=seed, learner=learner,
               metrics={"learner": learner, "reach_near": near, "reach_far": 1 - near, "actions": actions})


def test_branching_table_keeps_action_sources_apart():
    runs = [_run("dqn", s, 1.0, "true") for s in (0, 1)] + [_run("dqn", 0, 0.5, "pseudo")]
    runs += [_run("td0", 0, 0.0, "true"), _run("mc", 0, 0.1, "true")]
    head, rows = branching_table(runs)
    by = {(r[0], r[1]): r for r in rows}
    assert by[("dqn", "true")][2:5] == ["2 (0,1)", "1.00", "0.00"]
    assert by[("dqn", "pseudo")][2:5] == ["1 (0)", "0.50", "0.50"]
    assert by[("mc", "true")][5] == "s0:0.10/0.90"


SWEEP = Path(__file__).resolve().parents[1] / "results" / "branching" / "runs" / "sweep"


def test_committed_sweep_is_the_default_config_and_holds_the_claim():
    """results/branching/runs/sweep (`python -m vlv.train +sweep=branching seed=0,1,2`) is the claim at the
    experiment's sizes: every key its nine runs recorded under `model` and `branching` has today's
    default value (keys added since are not compared), and Q-learning reaches G_near in >= 80% of
    rollouts at each seed, TD(0) and MC in <= 20%. Re-executing it is `make test-claims` (minutes)."""
    runs = sorted(SWEEP.glob("*/metrics.json"))
    assert len(runs) == 9, runs
    seen = set()
    for path in runs:
        old = OmegaConf.to_container(OmegaConf.load(path.parent / "resolved_config.yaml"))
        name, seed = old["model"]["name"], old["seed"]
        cur = OmegaConf.to_container(compose_cfg(["+experiment=branching", f"model={name}", f"seed={seed}"]),
                                     resolve=True)
        for section in ("model", "branching"):
            now = cur[section]
            changed = {k: (v, now.get(k)) for k, v in old[section].items() if now.get(k) != v}
            assert not changed, f"{path.parent}: {section} (recorded, now) {changed}: rerun the sweep"
        m = json.loads(path.read_text())
        if name == "dqn":
            assert m["reach_near"] >= 0.8, (path, m["reach_near"])
        else:
            assert m["reach_near"] <= 0.2 and m["reach_far"] >= 0.8, (path, m["reach_near"], m["reach_far"])
        seen.add((name, seed))
    assert seen == {(n, s) for n in ("dqn", "td0", "mc") for s in (0, 1, 2)}


@pytest.mark.claim
def test_default_config_q_learning_reaches_near_goal_policy_evaluation_far(tmp_path):
    """The claim re-executed in the default configuration (conf/experiment/branching.yaml at seed 0):
    Q-learning reaches G_near in >= 80% of rollouts, TD(0) and MC in <= 20%. Faithful but smaller in two
    ways: 10 rollouts instead of 20, and 500 steps for TD(0) and MC (policy evaluation ranks south over
    north by ~0.1 at gamma 0.99 well before); Q-learning keeps the default 2000 x 256, the expensive part
    (about 6 minutes on one core). `make test-claims` runs it; `make test` checks the committed sweep."""
    cfg = compose_cfg(["+experiment=branching", "seed=0", "branching.rollouts=10"])
    assert cfg.model.gamma == 0.99 and cfg.branching.actions == "true"   # the paper's discount
    base = OmegaConf.to_container(cfg, resolve=True)
    base["trainer"] = {"enable_progress_bar": False}
    near, far = {}, {}
    for name in ("dqn", "td0", "mc"):
        model = {**with_learner(base["model"], name), **({} if name == "dqn" else {"steps": 500})}
        m = run_branching({**base, "model": model}, tmp_path / name)
        near[name], far[name] = m["reach_near"], m["reach_far"]
        if name == "dqn":   # what the rollout compares at B: arriving north beats arriving south
            assert m["branch_values"]["north"] > m["branch_values"]["south"], m
    assert near["dqn"] >= 0.8, near
    assert near["td0"] <= 0.2 and near["mc"] <= 0.2 and min(far["td0"], far["mc"]) >= 0.8, (near, far)
    out = plot_sweep(tmp_path, tmp_path / "maps.png", seed=0)
    assert out.stat().st_size > 1000


@pytest.mark.slow
def test_compare_branching_writes_figure_and_metrics(tmp_path):
    cfg = {
        "model": {"_target_": "vlv.learn.dqn.DQNLearner", "name": "dqn", "arch": "small", "width": 4,
                  "lr": 3e-3, "gamma": 0.99, "tau": 0.1,
                  "steps": 20, "batch_size": 16, "num_workers": 0},
        "branching": {"videos": 20, "far": 6, "image_size": 14, "rollouts": 2, "max_steps": 20, "seed": 0},
        "trainer": {"enable_progress_bar": False},
    }
    metrics = compare_branching(cfg, tmp_path)
    assert (tmp_path / "branching.png").stat().st_size > 1000
    saved = json.loads((tmp_path / "branching_metrics.json").read_text())
    assert set(saved) == set(metrics) == {"dqn", "td0", "mc"} and saved["dqn"]["videos"]["T3"] == 1


def test_cli_figure_draws_a_sweeps_value_maps(tmp_path):
    """`python -m vlv.studies.branching figure SWEEP_DIR OUT SEED`: the value maps of the runs under a sweep
    folder (here one hand-written run: a flat value map and one rollout), drawn without training."""
    from vlv.studies.branching.experiment import main

    world = BranchingWorld(far=6, image_size=14)
    vm = [[0.5 if world.free[y, x] else None for x in range(world.w)] for y in range(world.h)]
    run = tmp_path / "sweep" / "0"
    run.mkdir(parents=True)
    (run / "metrics.json").write_text(json.dumps({"learner": "dqn", "reach_near": 1.0, "reach_far": 0.0}))
    path = [list(world.starts[0]), list(world.branch)]
    (run / "branching_map.json").write_text(json.dumps({
        "value_map": vm, "paths": [{"goal": "near", "path": path}], "far": 6, "image_size": 14, "seed": 0}))
    assert main(["figure", str(tmp_path / "sweep"), str(tmp_path / "maps.png"), "0"]) == {}
    assert (tmp_path / "maps.png").stat().st_size > 1000
