"""Latent actions from video alone (LAQ, vlv.labels.latent): the refinement measurements on hand-made label
pairs, the latents recovering the three moves of a toy world, a store labelled with latents, and the
Q-learner with one head per latent whose value is the max over them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.test_labels_helpers import interaction_store
from vlv.data.datasets import QuadrupleDataset
from vlv.labels.latent import (
    LatentActionModel,
    assign_latents,
    build_latent,
    compact_codes,
    fit_latent,
    load_latent,
    train_latent,
)
from vlv.labels.pseudo import label_actions, pseudo_label
from vlv.labels.refinement import refinement
from vlv.learn.dqn import DQNLearner
from vlv.learn.policy_eval import TD0Learner
from vlv.learn.value_fn import load_value_function
from vlv.studies.branching.experiment import interaction, make_videos
from vlv.studies.branching.world import BranchingWorld

WARP = {"target_size": 7, "eps": 0.05, "restart_every": 100, "restart_ratio": 0.5, "lr": 1e-2}


# ---- the refinement measurements: known answers ------------------------------------------------------
def test_a_refinement_has_no_conditional_entropy_and_a_perfect_map():
    true = np.array([0, 0, 1, 1, 2, 2, 0])
    latent = np.array([0, 1, 2, 2, 3, 4, 0])    # FORWARD split over latents 0 and 1: a refinement
    r = refinement(true, latent, n_true=3, k=6)
    assert r["cond_entropy_bits"] == 0.0 and r["best_map_accuracy"] == 1.0
    assert r["purity"] == [1.0, 1.0, 1.0, 1.0, 1.0, None] and r["support"] == [2, 1, 2, 1, 1, 0]
    assert r["best_map"] == [0, 0, 1, 2, 2, -1] and r["actions_covered"] == 3 and r["latents_used"] == 5


def test_an_uninformative_latent_leaves_the_whole_action_entropy():
    true = np.array([0, 1, 2] * 4)
    r = refinement(true, np.zeros(12, np.int64), n_true=3, k=1)
    assert r["cond_entropy_bits"] == pytest.approx(math.log2(3), abs=1e-6)
    assert r["cond_entropy_bits"] == pytest.approx(r["action_entropy_bits"], abs=1e-6)
    assert r["best_map_accuracy"] == pytest.approx(1 / 3, abs=1e-6) and r["actions_covered"] == 1


def test_a_latent_that_mixes_two_actions_by_hand():
    # latent 0: two FORWARDs (pure); latent 1: one FORWARD and one LEFT (one bit), half the transitions
    r = refinement(np.array([0, 0, 0, 1]), np.array([0, 0, 1, 1]), n_true=3, k=2)
    assert r["cond_entropy_bits"] == pytest.approx(0.5)
    assert r["best_map_accuracy"] == pytest.approx(0.75) and r["purity"] == [1.0, 0.5]
    assert r["actions_covered"] == 1 and r["counts"] == [[2, 0, 0], [1, 1, 0]]
    with pytest.raises(ValueError, match="different numbers"):
        refinement(np.array([0, 1]), np.array([0]))
    with pytest.raises(ValueError, match=r"latents must be in \[0, 2\)"):
        refinement(np.array([0, 1]), np.array([0, 2]), k=2)


def test_compact_codes_drops_unused_codes_and_numbers_by_frequency():
    labels, order = compact_codes(np.array([5, 5, 2, 5, 2, 7]), k=8)
    assert order == [5, 2, 7] and labels.tolist() == [0, 0, 1, 0, 1, 2]


# ---- the latents recover the moves of a toy world ------------------------------------------------------
def _interaction_pairs(world: BranchingWorld, episodes: int, seed: int) -> tuple[torch.Tensor, ...]:
    """Random-action pairs of the branching world without the bumps (FORWARD into a wall: no change)."""
    eps = interaction(world, episodes, 30, np.random.default_rng(seed))
    obs = torch.from_numpy(np.concatenate([f[:-1] for f, _ in eps]))
    nxt = torch.from_numpy(np.concatenate([f[1:] for f, _ in eps]))
    act = torch.from_numpy(np.concatenate([a for _, a in eps]))
    moved = (obs != nxt).flatten(1).any(1)
    return obs[moved], nxt[moved], act[moved]


def _fit(k: int, pairs: list[dict[str, torch.Tensor]], steps: int = 600, seed: int = 0) -> LatentActionModel:
    torch.manual_seed(seed)
    model = build_latent({"k": k, **WARP})
    fit_latent(model, pairs, steps, 128, seed, {"enable_progress_bar": False})
    return model


@pytest.mark.parametrize("k", [3, 8])
def test_latents_recover_the_three_moves_of_a_toy_world(k: int):
    """Egocentric views of the branching world, uniformly random moves: the world is deterministic and
    every move is a different warp of the view, so K = 3 latents must be the three moves (held-out
    episodes: H(A | Z) = 0 and the best map exact) and K = 8 must refine them."""
    world = BranchingWorld(far=6, image_size=14)
    obs, nxt, act = _interaction_pairs(world, 100, seed=0)
    model = _fit(k, [{"obs": o, "next_obs": n} for o, n in zip(obs, nxt, strict=True)])
    t_obs, t_nxt, t_act = _interaction_pairs(world, 30, seed=1)      # other episodes
    codes, margin = assign_latents(model, t_obs, t_nxt)
    r = refinement(t_act.numpy(), codes, 3, k)
    assert r["cond_entropy_bits"] < 0.05 and r["best_map_accuracy"] >= 0.99, r
    assert r["actions_covered"] == 3 and margin.shape == codes.shape and (margin >= 0).all()
    if k == 3:
        assert r["latents_used"] == 3


def test_latents_refine_the_moves_of_the_branching_videos():
    """The branching experiment's videos (mostly FORWARD, the turns at corners and glances, the same
    transitions in a hundred videos): K = 3 latents learnt from their frames are still the three moves."""
    world = BranchingWorld(far=14, image_size=14)
    data, _ = make_videos(world, {"videos": 200, "mix": [0.5, 0.495, 0.005], "look_prob": 0.1, "seed": 0,
                                      "gamma": 0.99})
    model = _fit(3, data, steps=800)
    codes = np.concatenate([assign_latents(model, f[:-1], f[1:])[0] for f in data.frames])
    r = refinement(torch.cat(data.actions).numpy(), codes, 3, 3)
    assert r["best_map_accuracy"] >= 0.99 and r["actions_covered"] == 3, r


# ---- a frame store labelled with latent actions --------------------------------------------------------
def test_train_latent_on_a_store_and_label_it(tmp_path: Path):
    """The pipeline's path on random-action interaction in a rendered house: the model round-trips through
    its checkpoint, the labels carry the latents used (numbered by frequency), the learners' reader takes
    them, and the summary measures how the latents refine the true moves."""
    st = interaction_store()
    cfg = {"k": 8, **WARP, "target_size": 8, "steps": 150, "batch": 32, "view": 0, "eval_pairs": 400,
           "seed": 0, "num_workers": 0}
    ckpt = train_latent(st, cfg, {"enable_progress_bar": False}, tmp_path / "latent", logger=False)
    metrics = json.loads((tmp_path / "latent" / "latent_metrics.json").read_text())
    assert metrics["k"] == 8 and metrics["eval_pairs"] == 400 and 1 <= metrics["codes_used"] <= 8
    assert "refinement" in metrics  # interaction stores keep the true actions
    model = load_latent(tmp_path / "latent")
    front = np.asarray(st.frames(st.videos[0].name))[:, 0]
    fresh = torch.load(ckpt, weights_only=True)
    assert fresh["hyper_parameters"]["k"] == 8
    a1, _ = assign_latents(model, front[:-1], front[1:])
    a2, _ = assign_latents(load_latent(ckpt), front[:-1], front[1:])
    np.testing.assert_array_equal(a1, a2)

    out = pseudo_label(st, None, {"source": "true_rewards"}, None, tmp_path / "labels", progress=False,
                       latent_ckpt=ckpt)
    summary = json.loads((out / "summary.json").read_text())
    source, n = label_actions(out)
    assert source == "latent" == summary["action_source"] and n == summary["n_actions"] == len(
        summary["latent"]["codes"]) <= 8
    labels = np.concatenate([np.load(out / f"{v.name}.npz")["action"] for v in st.videos])
    assert set(labels.tolist()) == set(range(n))
    counts = np.bincount(labels)
    assert (np.diff(counts) <= 0).all()                              # label 0 is the most frequent latent
    ref = summary["refinement"]
    assert ref["transitions"] == len(labels) and ref["k"] == n
    chance = max(np.array(ref["counts"]).sum(0)) / len(labels)       # the most common move (~0.4)
    assert ref["best_map_accuracy"] > chance + 0.1, ref             # 0.57 here; 0.88 at K=3 and 600 steps
    ds = QuadrupleDataset(st, out)
    assert int(max(int(ds[i]["action"]) for i in range(len(ds)))) == n - 1
    with pytest.raises(ValueError, match="exclusive"):
        pseudo_label(st, None, {"source": "true_rewards"}, None, tmp_path / "x", true_actions=True,
                     latent_ckpt=ckpt)


# ---- Q over K latents: the value is the max over them ---------------------------------------------------
def test_dqn_over_k_latents_values_are_the_max_over_them(tmp_path: Path):
    import lightning.pytorch as pl

    learner = DQNLearner(n_actions=8, arch="small", width=4, image_size=16, gamma=0.9)
    images = torch.randint(0, 256, (5, 3, 16, 16), dtype=torch.uint8)
    q = learner.net(images)
    assert q.shape == (5, 8, 5)
    learner.eval()
    torch.testing.assert_close(learner.all_values(images), learner.net(images).amax(1))
    trainer = pl.Trainer(max_steps=0, logger=False, enable_checkpointing=False, enable_progress_bar=False)
    trainer.strategy.connect(learner)
    trainer.save_checkpoint(str(tmp_path / "value.ckpt"))
    vf = load_value_function(tmp_path / "value.ckpt")
    assert vf.q_values(images).shape == (5, 8, 5)
    torch.testing.assert_close(vf.all_values(images), learner.all_values(images))
    with pytest.raises(ValueError, match="state-value"):
        TD0Learner(n_actions=8, arch="small", width=4, image_size=16)


# ---- the pipeline's latent path ------------------------------------------------------------------------
def test_the_pipeline_keeps_one_action_source(tmp_path: Path):
    """The `latent` stage needs actions=latent; latent actions and the true-actions ablation exclude each
    other; laq_yt's stages name neither interaction nor the inverse model (artifacts.json: the e2e test)."""
    from tests.conftest import compose_cfg
    from vlv.pipeline.stages import Pipeline, latent_actions

    base = ["scale=tiny", f"paths.root={tmp_path}", "logger=csv"]
    vlv = compose_cfg(["+experiment=vlv_yt", *base])
    assert not latent_actions(vlv)
    with pytest.raises(ValueError, match="needs actions=latent"):
        Pipeline(vlv, tmp_path).get("latent")
    laq = compose_cfg(["+experiment=laq_yt", *base, "actions.k=32"])
    assert latent_actions(laq) and laq.actions.k == 32
    assert not {"interaction", "inverse"} & set(laq.stages) and "latent" in laq.stages
    both = compose_cfg(["+experiment=laq_yt", *base, "ablation=true_actions"])
    with pytest.raises(ValueError, match="exclude each other"):
        Pipeline(both, tmp_path).get("labels")


def test_branching_with_latent_actions_runs_through(tmp_path: Path):
    """`branching.actions=latent` at smoke sizes: the latents label the videos, the Q-net has a head per
    latent used and the metrics carry their refinement of the true moves (the claim at the experiment's
    sizes: results/branching/runs/latent/, `+sweep=branching_latent seed=0,1,2`)."""
    from vlv.studies.branching.experiment import run_branching

    cfg = {
        "model": {"_target_": "vlv.learn.dqn.DQNLearner", "name": "dqn", "arch": "small", "width": 4,
                  "lr": 3e-3, "gamma": 0.99, "tau": 0.1, "steps": 10, "batch_size": 16, "num_workers": 0},
        "branching": {"videos": 20, "far": 6, "image_size": 14, "rollouts": 1, "max_steps": 10, "seed": 0,
                      "actions": "latent", "latent": {"k": 4, "steps": 150}},
        "trainer": {"enable_progress_bar": False},
    }
    m = run_branching(cfg, tmp_path)
    lat = m["latent"]
    assert m["actions"] == "latent" and lat["k"] == 4 and 1 <= lat["n_actions"] <= 4
    assert len(m["branch_values"]["q_at_b"]) == lat["n_actions"]       # one Q head per latent used
    assert lat["refinement"]["transitions"] == m["quadruples"]
