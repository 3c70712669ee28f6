"""The world's ceiling: how well could a value function that sees more than RGB point the way?

Every learned value function is at chance on the direction probe's hidden targets (`vlv.studies.probe`,
`within_30_hidden`), the oracle near 0.9. This measures what lies between: value functions given
privileged inputs, each scored by the same `direction_probe` on the same poses (15 E_train houses,
24 poses each, probe seed 1, as `python -m vlv.studies.probe` by default):

- `rooms`: a CNN on the per-pixel room-type map of each view (`vlv.sim.room_maps`), regressed on
  the oracle's gamma ** steps (gamma 0.99, `vlv.studies.ceiling_fit`);
- `seg`: the same CNN on the true segmentation (targets, context objects, structure);
- `rgb`: the same CNN on the RGB image, the control: same architecture, same views, same targets,
  so a gap to `rooms` / `seg` is the input's, not the regressor's;
- `room_graph`: no learning; head for the nearest room of a kind that usually holds the class
  (`vlv.studies.room_graph`, the prior counted over the training houses).

The regressors train on views of houses disjoint from the probed ones (E_video by default), so
the ceiling is what generalises to unseen houses; `--in-dist-views` adds the same regressors
trained on other poses of the probed split (`*_in_dist`). Nothing is tuned on the probe's poses:
early stopping reads a held-out tenth of the training views. Reference lines: `chance` (3/12),
`random` (random scores on these poses) and `oracle` (the true values, gamma 0.99).

    python -m vlv.studies.ceiling --out results/small/ceiling/ceiling_seed0.jsonl

writes one JSON line per predictor: name, n, within_30 / _hidden / _visible with their 90% Wilson
intervals (`*_ci`), the probe's other keys, and for trained ones the number of training views and
the houses they came from.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from vlv.nav.oracle_values import OracleValueFunction
from vlv.sim.classes import ROOM_TYPES, TARGET_CLASSES
from vlv.sim.splits import make_split
from vlv.sim.world import World
from vlv.studies.ceiling_fit import CHANNELS, RegressorValueFunction, fit_regressor, render_view_set
from vlv.studies.probe import (
    CHANCE,
    MIN_POSES,
    ProbeFrames,
    ProbePose,
    direction_probe,
    probe_poses,
    render_probe_frames,
)
from vlv.studies.room_graph import RoomGraphValueFunction, room_prior

KEYS = ("n", "within_30", "within_30_ci", "within_30_hidden", "within_30_hidden_ci", "within_30_visible",
        "within_30_visible_ci", "n_visible")


class RandomValueFunction:
    """Seeded uniform random scores: chance measured on the probe's own poses."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def values(self, images: torch.Tensor, classes: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(self.rng.random(len(images)))


def _record(name: str, scores: dict[str, Any], **extra: Any) -> dict[str, Any]:
    """The probe's scores with the headline keys first, then the rest, then `extra`."""
    head = {k: scores[k] for k in KEYS if k in scores}
    return {"name": name, **head, **{k: v for k, v in scores.items() if k not in head}, **extra}


def _subset(frames: ProbeFrames, idx: np.ndarray) -> ProbeFrames:
    return ProbeFrames(*(a[idx] for a in frames))


def probe_room_graph(prior_houses: Sequence[Any], prior_label: str, worlds: Sequence[World],
                     poses: Sequence[ProbePose], frames: ProbeFrames, blocked: str = "navigable"
                     ) -> dict[str, Any]:
    """The room-graph predictor's record, with its scores apart for poses outside a candidate room."""
    vf = RoomGraphValueFunction(room_prior(prior_houses), blocked=blocked)
    scores = direction_probe(vf, worlds, poses, frames=frames, progress=False)
    outside = []
    for p in poses:
        vf.bind(worlds[p.world])
        outside.append(not vf.in_candidate_room(p.x, p.y, p.c))
    out_idx = np.flatnonzero(outside)
    out_poses = [poses[int(i)] for i in out_idx]
    out_scores = direction_probe(vf, worlds, out_poses, frames=_subset(frames, out_idx),
                                 progress=False) if out_poses else {}
    kinds = {TARGET_CLASSES[c]: [ROOM_TYPES[k] for k in ks] for c, ks in enumerate(vf.kinds)}
    name, what = ("room_graph", "furniture") if blocked == "navigable" else ("room_graph_walls_only", "walls")
    what = f"nearest room of a candidate kind, layout geodesic; {what} block views"
    return _record(name, scores, predictor=what,
                   prior_houses=prior_label, candidate_kinds=kinds,
                   outside_candidate_room={k: out_scores[k] for k in KEYS if k in out_scores})


def fit_and_probe(split: str, houses: Sequence[Any], per_house: int, seed: int, inputs: Sequence[str],
                  suffix: str, worlds: Sequence[World], poses: Sequence[ProbePose], frames: ProbeFrames,
                  args: argparse.Namespace, emit: Any) -> None:
    """Render training views of `houses`, fit one regressor per input kind, probe each, emit records."""
    t0 = time.process_time()
    views = render_view_set(houses, per_house, seed, args.img_size, split=split)
    render_s = round(time.process_time() - t0, 1)
    for inp in inputs:
        net, info = fit_regressor(views, inp, epochs=args.epochs, seed=args.fit_seed)
        vf = RegressorValueFunction(net, inp)
        scores = direction_probe(vf, worlds, poses, frames=frames, progress=False)
        emit(_record(inp + suffix, scores, predictor=f"CNN on the {inp} input, MSE on 0.99**steps",
                     train_split=split, train_houses=f"{split}[0:{len(houses)}]",
                     views_per_house=per_house, view_seed=seed, render_cpu_s=render_s, **info))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vlv.studies.ceiling", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON lines to this file")
    ap.add_argument("--houses", type=int, default=15, help="first N houses of the probed split")
    ap.add_argument("--per-house", type=int, default=24, help="probe poses per house")
    ap.add_argument("--seed", type=int, default=1, help="probe pose seed (the probe CLI's default)")
    ap.add_argument("--world-seed", type=int, default=0)
    ap.add_argument("--img-size", type=int, default=64)
    ap.add_argument("--train-split", default="video", help="houses the regressors train on (not 'train')")
    ap.add_argument("--train-houses", type=int, default=85)
    ap.add_argument("--views-per-house", type=int, default=80)
    ap.add_argument("--in-dist-views", type=int, default=400,
                    help="views per probed house for the *_in_dist regressors (0: skip them)")
    ap.add_argument("--inputs", default="rooms,seg,rgb", help="comma-separated regressor inputs")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--view-seed", type=int, default=100, help="seed of the training views' poses")
    ap.add_argument("--fit-seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = ap.parse_args(argv)
    inputs = [s for s in args.inputs.split(",") if s]
    if bad := [s for s in inputs if s not in CHANNELS]:
        ap.error(f"unknown inputs {bad}; expected some of {tuple(CHANNELS)}")
    if args.train_split == "train":
        ap.error("--train-split must differ from the probed split 'train' (use --in-dist-views)")
    torch.set_num_threads(args.threads)
    cpu0 = time.process_time()
    lines: list[dict[str, Any]] = []

    def emit(rec: dict[str, Any]) -> None:
        rec["cpu_s_total"] = round(time.process_time() - cpu0, 1)
        lines.append(rec)
        print(json.dumps(rec), flush=True)
        if args.out is not None:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text("".join(json.dumps(r) + "\n" for r in lines))

    worlds = [World(h, args.img_size) for h in make_split(args.world_seed, "train", args.houses)]
    try:
        poses = probe_poses(worlds, args.per_house, args.seed)
        if len(poses) < MIN_POSES:
            print(f"warning: {len(poses)} probe poses, fewer than {MIN_POSES}", file=sys.stderr)
        frames = render_probe_frames(worlds, poses)
        common = {"probe_split": f"train[0:{args.houses}]", "probe_seed": args.seed,
                  "world_seed": args.world_seed}
        emit({"name": "chance", **CHANCE, **common})
        emit(_record("random", direction_probe(RandomValueFunction(0), worlds, poses, frames=frames,
                                               progress=False), **common))
        emit(_record("oracle", direction_probe(OracleValueFunction(gamma=0.99), worlds, poses,
                                               frames=frames, progress=False), **common))
        train_houses = make_split(args.world_seed, args.train_split, args.train_houses)
        for blocked in ("navigable", "layout"):
            emit({**probe_room_graph(train_houses, f"{args.train_split}[0:{args.train_houses}]", worlds,
                                     poses, frames, blocked), **common})
        fit_and_probe(args.train_split, train_houses, args.views_per_house, args.view_seed, inputs, "",
                      worlds, poses, frames, args, lambda r: emit({**r, **common}))
        if args.in_dist_views > 0:
            probed = [w.house for w in worlds]
            fit_and_probe("train", probed, args.in_dist_views, args.view_seed + 1, inputs, "_in_dist",
                          worlds, poses, frames, args, lambda r: emit({**r, **common}))
    finally:
        for w in worlds:
            w.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
