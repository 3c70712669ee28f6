"""Double DQN: targets on hand-made tensors, convergence to Q* on a chain MDP, resume, the value API."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch
from torch.utils.data import TensorDataset

from tests import chain_mdp as chain
from vlv.learn import load_value_function
from vlv.learn.datamodule import make_loader, nstep_parts, with_nstep, with_returns
from vlv.learn.dqn import DQNLearner, double_dqn_target, vanilla_dqn_target
from vlv.learn.fit import fit_learner

QUIET = {"enable_progress_bar": False, "accelerator": "cpu"}




def test_double_and_vanilla_targets_differ_where_online_and_target_disagree():
    # one transition, 3 actions, 2 classes; class 0: online prefers a=0, target values a=0 at 0.2, max 0.8
    q_online = torch.tensor([[[0.9, 0.1], [0.1, 0.1], [0.0, 0.7]]])   # (B=1, A=3, C=2)
    q_target = torch.tensor([[[0.2, 0.3], [0.8, 0.4], [0.1, 0.5]]])
    r = torch.tensor([[0.0, 0.0]])
    dd = double_dqn_target(q_online, q_target, r, 0.5)
    va = vanilla_dqn_target(q_target, r, 0.5)
    assert torch.allclose(dd, torch.tensor([[0.1, 0.25]]))       # 0.5*Q_t(a*=0) ; 0.5*Q_t(a*=2)
    assert torch.allclose(va, torch.tensor([[0.4, 0.25]]))       # 0.5*max Q_t
    assert dd[0, 0] < va[0, 0] and dd[0, 1] == va[0, 1]           # same where the argmaxes agree


def test_targets_are_clipped_to_unit_interval():
    q = torch.tensor([[[0.9], [1.5], [-3.0]]])
    assert double_dqn_target(q, q, torch.tensor([[1.0]]), 0.99).item() == 1.0   # 1 + 0.99*1.5 -> 1
    assert vanilla_dqn_target(q, torch.tensor([[1.0]]), 0.99).item() == 1.0
    neg = torch.tensor([[[-2.0], [-1.0], [-3.0]]])
    assert double_dqn_target(neg, neg, torch.tensor([[0.0]]), 0.99).item() == 0.0
    assert vanilla_dqn_target(neg, torch.tensor([[0.0]]), 0.99).item() == 0.0


# updates of the chain learners: every assertion below holds with a margin at 160 (2026-12-25)
CHAIN_STEPS = 160


def test_dqn_converges_to_q_star_on_chain(tmp_path):
    gamma = 0.9
    torch.manual_seed(0)
    data = chain.videos(60, seed=0)
    learner = DQNLearner(image_size=8, width=4, gamma=gamma, lr=3e-3, tau=0.1)
    loader = make_loader(data, 64, CHAIN_STEPS, seed=0)
    fit_learner(learner, loader, tmp_path, CHAIN_STEPS, QUIET, logger=False)
    vf = load_value_function(tmp_path / "value.ckpt")
    # videos end at the goal, so only the N-1 non-goal states have data
    q = vf.q_values(torch.from_numpy(chain.all_images()))[: chain.N - 1, :, chain.GOAL_CLASS].numpy()
    err = np.abs(q - chain.q_star(gamma)[: chain.N - 1])
    assert err.max() < 0.08, f"Q far from Q*: max error {err.max():.3f}\n{q}\n{chain.q_star(gamma)}"
    # f(I, c) = max_a Q: the optimal value, not the behaviour policy's (much lower far from the goal)
    v = vf.values(torch.from_numpy(chain.all_images()), torch.full((chain.N,), chain.GOAL_CLASS)).numpy()
    assert np.abs(v - chain.q_star(gamma).max(1))[: chain.N - 1].max() < 0.08
    assert v[0] - chain.v_behaviour(gamma)[0] > 0.15


def test_resume_from_last_ckpt_continues_the_step_count(tmp_path):
    class Counting(DQNLearner):
        calls = 0

        def training_step(self, batch, batch_idx):
            Counting.calls += 1
            return super().training_step(batch, batch_idx)

    data = chain.videos(10, seed=1)
    learner = Counting(image_size=8, width=4, target_sync=5)
    fit_learner(learner, make_loader(data, 8, 100), tmp_path, 6, QUIET, logger=False, ckpt_every=3)
    last = tmp_path / "checkpoints" / "last.ckpt"
    assert last.is_file() and torch.load(last, weights_only=True)["global_step"] == 6
    first_weights = {k: v.clone() for k, v in learner.state_dict().items()}
    resumed = Counting(image_size=8, width=4, target_sync=5)
    fit_learner(resumed, make_loader(data, 8, 100), tmp_path, 10, QUIET, logger=False, ckpt_every=3)
    assert resumed.global_step == 10
    assert Counting.calls == 6 + 4                    # the second run did only the 4 missing steps
    assert torch.load(tmp_path / "value.ckpt", weights_only=True)["global_step"] == 10
    # the resumed run draws new batches instead of replaying the first ones
    a, b = make_loader(data, 8, 100, seed=0), make_loader(data, 8, 100, seed=0)
    assert torch.equal(next(iter(a))["t"], next(iter(b))["t"])
    b.reseed(6)
    assert not torch.equal(next(iter(a))["t"], next(iter(b))["t"]) or not torch.equal(
        next(iter(a))["video"], next(iter(b))["video"])
    # it started from the saved weights, not from a fresh init
    fresh = Counting(image_size=8, width=4)
    key = "net.head.3.weight"
    assert not torch.equal(first_weights[key], fresh.state_dict()[key])


def test_snapshots_keep_the_weights_of_the_steps_asked_for(tmp_path):
    data = chain.videos(10, seed=1)
    learner = DQNLearner(image_size=8, width=4, target_sync=5)
    final = fit_learner(learner, make_loader(data, 8, 100), tmp_path, 8, QUIET, logger=False,
                        snapshots=[3, 6])
    snaps = sorted(p.name for p in (tmp_path / "snapshots").iterdir())
    assert snaps == ["step_3.ckpt", "step_6.ckpt"]                 # nothing else, no temporary files
    key = "net.head.3.weight"
    weights = {}
    for name, step in (("step_3.ckpt", 3), ("step_6.ckpt", 6)):
        ckpt = torch.load(tmp_path / "snapshots" / name, weights_only=True)
        assert ckpt["global_step"] == step
        weights[step] = ckpt["state_dict"][key]
        load_value_function(tmp_path / "snapshots" / name)          # loads like value.ckpt
    final_w = torch.load(final, weights_only=True)["state_dict"][key]
    assert not torch.equal(weights[3], weights[6]) and not torch.equal(weights[6], final_w)
    with pytest.raises(ValueError, match="positive"):
        fit_learner(DQNLearner(image_size=8, width=4), make_loader(data, 8, 10), tmp_path / "x", 2, QUIET,
                    logger=False, snapshots=[0])


def _chain_q(tmp_path, gamma: float, return_bound: bool = False, n_step: int = 1, **sync) -> np.ndarray:
    """Q(s, a, goal) of the N-1 non-goal chain states after 160 steps on 60 behaviour videos."""
    torch.manual_seed(0)
    data = chain.videos(60, seed=0)
    data = with_returns(with_nstep(data, n_step, gamma) if n_step > 1 else data, gamma)
    learner = DQNLearner(image_size=8, width=4, gamma=gamma, lr=3e-3, return_bound=return_bound,
                         n_step=n_step, **sync)
    loader = make_loader(data, 64, CHAIN_STEPS, seed=0)
    fit_learner(learner, loader, tmp_path, CHAIN_STEPS, QUIET, logger=False)
    vf = load_value_function(tmp_path / "value.ckpt")
    return vf.q_values(torch.from_numpy(chain.all_images()))[: chain.N - 1, :, chain.GOAL_CLASS].numpy()


def test_return_bound_keeps_q_star_and_carries_rewards_back_without_target_syncs(tmp_path):
    gamma = 0.9
    q_star = chain.q_star(gamma)[: chain.N - 1]
    # with target updates: the same fixed point as plain Double DQN
    bound = _chain_q(tmp_path / "a", gamma, True, tau=0.1)
    assert np.abs(bound - q_star).max() < 0.08, f"{bound}\n{q_star}"
    # with no target update after step 0, plain DQN learns one backup: only the step into the goal
    plain_frozen = _chain_q(tmp_path / "b", gamma, False, target_sync=10**6)
    bound_frozen = _chain_q(tmp_path / "c", gamma, True, target_sync=10**6)
    fwd = chain.FORWARD
    assert plain_frozen[:3, fwd].max() < 0.15, plain_frozen                     # Q*: 0.73, 0.81, 0.9
    assert (bound_frozen[:3, fwd] > 0.4).all(), bound_frozen                    # the tours' returns got there
    assert (bound_frozen <= q_star + 0.05).all(), f"{bound_frozen}\n{q_star}"   # a lower bound, never above


def test_return_bound_needs_returns_in_the_batch():
    learner = DQNLearner(image_size=8, width=4, return_bound=True)
    batch = next(iter(make_loader(chain.videos(4, seed=0), 4, 1)))
    with pytest.raises(ValueError, match="return_bound needs batch key 'return'"):
        learner.q_loss(batch)


def test_late_fusion_learner_keeps_its_fusion_through_the_checkpoint(tmp_path):
    """A 4-view learner with fusion="late" trains, and the value function loaded from its checkpoint is
    the same late-fusion network giving the same values."""
    learner = DQNLearner(image_size=8, width=4, views=4, fusion="late")
    assert learner.net.late and learner.net.conv[0].in_channels == learner.net.trunk.out_channels
    fit_learner(learner, make_loader(_pano_data(), 4, 2), tmp_path, 2, QUIET, logger=False)
    vf = load_value_function(tmp_path)
    assert vf.learner.net.late
    imgs = torch.randint(0, 256, (3, 12, 8, 8), dtype=torch.uint8)
    assert torch.allclose(vf.all_values(imgs), learner.eval().all_values(imgs), atol=1e-6)


def test_value_function_api_and_errors(tmp_path):
    learner = DQNLearner(image_size=8, width=4, views=4)
    fit_learner(learner, make_loader(_pano_data(), 4, 2), tmp_path, 2, QUIET, logger=False)
    vf = load_value_function(tmp_path)
    assert (vf.views, vf.image_size, vf.name) == (4, 8, "dqn")
    imgs = torch.randint(0, 256, (6, 12, 8, 8), dtype=torch.uint8)
    allv = vf.all_values(imgs)
    assert allv.shape == (6, 5)
    v = vf.values(imgs, torch.tensor([0, 1, 2, 3, 4, 0]))
    assert torch.allclose(v, allv[torch.arange(6), torch.tensor([0, 1, 2, 3, 4, 0])])
    assert torch.allclose(allv, vf.q_values(imgs).amax(1))
    with pytest.raises(ValueError, match="shape"):
        vf.all_values(torch.zeros(2, 3, 8, 8, dtype=torch.uint8))   # one view given to a 4-view net
    with pytest.raises(ValueError, match="class indices"):
        vf.values(imgs, torch.full((6,), 5))
    with pytest.raises(FileNotFoundError, match="nope"):
        load_value_function(tmp_path / "nope.ckpt")
    bad = tmp_path / "bad.ckpt"
    torch.save({"state_dict": {}}, bad)
    with pytest.raises(ValueError, match="not a value-learner checkpoint"):
        load_value_function(bad)


def _pano_data():
    from vlv.learn.datamodule import VideoQuadruples

    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (5, 4, 8, 8, 3), dtype=np.uint8)]    # (T, V, H, W, 3) like the store
    return VideoQuadruples(frames, [np.array([0, 1, 2, 0])], [np.zeros((5, 5), np.float32)])


def test_nstep_parts_worked_by_hand():
    gamma = 0.5
    r = np.zeros((6, 5), np.float32)
    r[3, 0] = 1.0                                    # class 0 rewarded at frame 3, class 1 never
    partial, discount, ahead = nstep_parts(r, 2, gamma)
    assert ahead.tolist() == [2, 2, 2, 2, 1]         # the video's end cuts the last window short
    assert partial[:, 0].tolist() == [0.0, 0.5, 1.0, 0.0, 0.0]    # gamma^(k-1) for the first reward k
    assert discount[:, 0].tolist() == [0.25, 0.0, 0.0, 0.25, 0.5]  # 0 once rewarded, else gamma^ahead
    assert partial[:, 1].tolist() == [0.0] * 5 and discount[:, 1].tolist() == [0.25] * 4 + [0.5]
    p1, d1, a1 = nstep_parts(r, 1, gamma)            # n = 1: the one-step target's own parts
    assert np.array_equal(p1, r[1:]) and np.allclose(d1, gamma * (1 - r[1:])) and (a1 == 1).all()
    with pytest.raises(ValueError, match="n >= 1"):
        nstep_parts(r, 0, gamma)


def test_nstep_parts_unroll_the_clipped_one_step_backup():
    """clip(partial + discount * Q(I_t+ahead)) equals the one-step clipped backup applied `ahead` times."""
    rng = np.random.default_rng(0)
    gamma, n = 0.9, 4
    r = (rng.random((40, 5)) < 0.15).astype(np.float32)
    q = rng.random((40, 5))
    partial, discount, ahead = nstep_parts(r, n, gamma)
    for t in range(39):
        y = q[t + ahead[t]]
        for j in range(ahead[t], 0, -1):
            y = np.clip(r[t + j] + gamma * y, 0.0, 1.0)
        assert np.allclose(np.clip(partial[t] + discount[t] * q[t + ahead[t]], 0, 1), y), t


def test_nstep_carries_rewards_n_frames_per_target_sync(tmp_path):
    gamma = 0.9
    q_star = chain.q_star(gamma)[: chain.N - 1]
    fwd = chain.FORWARD
    # with no target update after step 0, one-step DQN learns only the step into the goal (see above);
    # a 3-step target reaches states 1 and 2 through the tours' own next frames, never state 0
    frozen = _chain_q(tmp_path / "a", gamma, n_step=3, target_sync=10**6)
    assert frozen[3, fwd] > 0.9 and frozen[2, fwd] > 0.6 and frozen[1, fwd] > 0.2, frozen
    assert frozen[0, fwd] < 0.15, frozen                             # the goal is 4 frames away
    assert (frozen <= q_star + 0.05).all(), f"{frozen}\n{q_star}"   # the tours' windows: at most Q*
    # with target updates: every state's value, rising toward the goal, below Q* by the tours' detours
    # inside the window (the off-policy bias of n > 1)
    synced = _chain_q(tmp_path / "b", gamma, n_step=3, tau=0.1)
    assert (np.diff(synced[:, fwd]) > 0).all(), synced
    assert synced[0, fwd] > frozen[0, fwd] + 0.3, f"{synced}\n{frozen}"  # syncs carry it to state 0
    # within 0.25 of Q* (0.15 with the packages of 2026-12-25: the bias plus 160 steps' error)
    assert np.abs(synced[:, fwd] - q_star[:, fwd]).max() < 0.25, f"{synced}\n{q_star}"
    assert (synced <= q_star + 0.05).all(), f"{synced}\n{q_star}"


def test_nstep_needs_its_batch_keys_and_a_valid_n():
    learner = DQNLearner(image_size=8, width=4, n_step=3)
    batch = next(iter(make_loader(chain.videos(4, seed=0), 4, 1)))
    with pytest.raises(ValueError, match="n_step > 1 needs batch key 'nstep_obs'"):
        learner.q_loss(batch)
    with pytest.raises(ValueError, match="n_step must be >= 1"):
        DQNLearner(image_size=8, width=4, n_step=0)
    both = with_returns(with_nstep(chain.videos(4, seed=0), 3, 0.9), 0.9)   # n-step and the return bound
    item = both[0]
    assert {"nstep_obs", "nstep_reward", "nstep_discount", "return"} <= set(item)


def _draw_with_a_worker(seed: int) -> list[list[float]]:
    loader = make_loader(TensorDataset(torch.arange(10.0)), batch_size=2, steps=3, num_workers=1, seed=seed)
    return [batch[0].tolist() for batch in loader]


def test_a_loader_with_workers_runs_inside_a_joblib_job():
    """A sweep job of `hydra/launcher=joblib` runs in a loky process, whose default multiprocessing
    context cannot start a DataLoader worker; the learners' loaders name their own context."""
    from joblib import Parallel, delayed

    [drawn] = Parallel(n_jobs=2, backend="loky")(delayed(_draw_with_a_worker)(3) for _ in range(1))
    loader = make_loader(TensorDataset(torch.arange(10.0)), batch_size=2, steps=3, num_workers=0, seed=3)
    assert drawn == [batch[0].tolist() for batch in loader]


def test_a_temp_dir_too_long_for_the_workers_socket_is_a_clear_error():
    """Loader workers send batches through a Unix socket under TMPDIR (at most 107 bytes of path); past
    that a worker fails in its sending thread and the loader waits forever. `loader_context` says so
    first, naming TMPDIR, and a 75-character TMPDIR (the longest that fits) still loads."""
    import subprocess
    import sys
    import tempfile

    code = ("from vlv.learn.datamodule import make_loader; from torch.utils.data import TensorDataset; "
            "import torch; print(sum(len(b[0]) for b in make_loader(TensorDataset(torch.arange(8.0)), "
            "batch_size=2, steps=4, num_workers=2, seed=0)))")
    with tempfile.TemporaryDirectory(dir="/tmp") as base:
        for length, ok in ((75, True), (76, False)):
            tmp = base + "/" + "x" * (length - len(base) - 1)
            os.mkdir(tmp)
            r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                               env={**os.environ, "TMPDIR": tmp})
            if ok:
                assert r.returncode == 0 and r.stdout.split() == ["8"], r.stderr[-2000:]
            else:
                assert r.returncode != 0 and "(TMPDIR) is too long for DataLoader workers" in r.stderr


def _square_in_a_spawned_pool(x: int) -> int:
    from concurrent.futures import ProcessPoolExecutor

    from vlv.data.parallel import spawn_context

    with ProcessPoolExecutor(1, mp_context=spawn_context()) as pool:
        return pool.submit(pow, x, 2).result(timeout=120)


def test_a_spawned_pool_starts_inside_a_joblib_job():
    """The evaluation's and the data builders' spawned workers start inside a loky job too (a spawned
    child sets its parent's default start method first, and loky's is not one it can set)."""
    from joblib import Parallel, delayed

    squares = Parallel(n_jobs=2, backend="loky")(delayed(_square_in_a_spawned_pool)(x) for x in (3, 4))
    assert squares == [9, 16]
