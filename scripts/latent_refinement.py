"""How well latent actions (vlv.labels.latent, LAQ) refine the true actions, for several K, where the true
actions are known: the branching world's videos, and a frame store with true actions (V_syn).

    python scripts/latent_refinement.py OUT.json [--k 3 8 32] [--seeds 0 1 2] [--steps 1000]
        [--store DATA_SYN_DIR [--store-only] [--store-steps 800] [--batch 64] [--target-size 16]]

Branching: the latent model of `conf/experiment/branching.yaml` (`branching.latent`, K varied) learnt from
the videos of each seed, measured on every transition (what `branching.actions=latent` labels). Store: the
model of `conf/actions/latent.yaml` (K varied) trained by `train_latent` on the store (its front view) and
measured on all of its pairs. Prints a markdown table and writes every measurement to OUT.json.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from vlv.data.datasets import PairDataset
from vlv.data.store import FrameStore
from vlv.labels.latent import assign_latents, load_latent, train_latent
from vlv.labels.refinement import refinement
from vlv.studies.branching.experiment import _opts, latent_label, make_videos
from vlv.studies.branching.world import BranchingWorld
from vlv.sim.classes import NUM_MOVE_ACTIONS

KEYS = ("latents_used", "cond_entropy_bits", "action_entropy_bits", "best_map_accuracy", "actions_covered")


def branching(k: int, seed: int, steps: int) -> dict[str, Any]:
    opts = _opts({"branching": {"seed": seed, "image_size": 14, "latent": {"k": k, "steps": steps}}})
    opts["gamma"] = 0.99
    data, _ = make_videos(BranchingWorld(far=14, image_size=14), opts)
    return latent_label(data, opts)


def store(path: str, k: int, seed: int, steps: int, batch: int, size: int) -> dict[str, Any]:
    cfg = {"k": k, "target_size": size, "eps": 0.05, "restart_every": 100, "restart_ratio": 0.5,
           "init_noise": 1.0, "lr": 1e-2, "steps": steps, "batch": batch, "view": 0, "eval_pairs": 0,
           "seed": seed, "num_workers": 0}
    st = FrameStore(path)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        ckpt = train_latent(st, cfg, {"enable_progress_bar": False}, tmp, logger=False)
        seconds = time.perf_counter() - t0
        model = load_latent(ckpt)
    pairs = PairDataset(st, view=0)
    codes, true = [], []
    for i, name in enumerate(pairs.reader.names):
        front = np.asarray(st.frames(name))[:, 0]
        codes.append(assign_latents(model, front[:-1], front[1:])[0])
        true.append(pairs.actions[i])
    z, a = np.concatenate(codes), np.concatenate(true)
    known = (a >= 0) & (a < NUM_MOVE_ACTIONS)
    return {"k": k, "train_seconds": round(seconds, 1), "restarts": model.restarts,
            "refinement": refinement(a[known], z[known], NUM_MOVE_ACTIONS, k)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--k", type=int, nargs="+", default=[3, 8, 32])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--steps", type=int, default=1000, help="branching latent model steps")
    ap.add_argument("--store", default=None, help="a frame store with true actions (V_syn)")
    ap.add_argument("--store-only", action="store_true", help="measure on the store only")
    ap.add_argument("--store-steps", type=int, default=800)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--target-size", type=int, default=16)
    args = ap.parse_args()
    rows: list[dict[str, Any]] = []
    for k in args.k:
        for seed in args.seeds:
            if not args.store_only:
                rows.append({"where": "branching", "seed": seed, **branching(k, seed, args.steps)})
            if args.store:
                rows.append({"where": str(args.store), "seed": seed,
                             **store(args.store, k, seed, args.store_steps, args.batch, args.target_size)})
            Path(args.out).write_text(json.dumps(rows, indent=2))
    print("| where | K | seed | latents used | H(A|Z) bits | H(A) bits | best-map acc. | actions covered |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        f = r["refinement"]
        where = "branching videos" if r["where"] == "branching" else "store"
        print(f"| {where} | {r['k']} | {r['seed']} | " + " | ".join(str(f[key]) for key in KEYS) + " |")


if __name__ == "__main__":
    main()
