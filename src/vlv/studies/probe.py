"""Direction probe: does a value function point the way to the target?

The high-level policy picks, among a node's 12 views, the direction whose f(I, c) is highest. This
probe measures that choice apart from the rest of the policy (mapping, spatial consistency, the
low level). At random navigable poses of a split, 1.5-8 m from the nearest instance of a random
target class, it renders the 12 views, scores them with the value function as the agent does
(`vlv.nav.agents.value_batch`, so 4-view networks get their front/left/back/right stacks), and
compares the best-scored view with the true best direction: the one whose point `probe_m` ahead
has the smallest geodesic distance to the class.

    python -m vlv.studies.probe base=.cache/vlv/learner/KEY true_rewards=.cache/vlv/learner/KEY2 oracle=oracle

prints, per value function, the fraction of poses whose best view lies within 30 and 60 degrees of
the true best direction (chance: 3/12 and 5/12), the mean angular error, the mean contrast (best
view's value minus the median of the 12), as JSON lines, and `distance_rank_corr`: the rank
correlation between a pose's best value and minus its geodesic distance. The first numbers are the
within-node choice; the last is what the policy uses when it compares views of different nodes.

The same numbers are split by whether the target is in sight: `within_30_visible` over the poses
where at least one of the 12 views shows the target (simulator segmentation, the tours' visibility
rule), `within_30_hidden` over the rest, and `shows_target`, the fraction of in-sight poses whose
best-scored view is one that shows it (`shows_target_chance`: the mean fraction of such views).

Each of the three within-30 fractions comes with a 90% Wilson score interval (`within_30_ci`,
`within_30_visible_ci`, `within_30_hidden_ci`, [lo, hi]). Wilson rather than a bootstrap: it is
exact to compute, needs no seed, and stays inside [0, 1] with sensible width at the small n of the
in-sight subset. It treats poses as independent; 24 poses share each house, so an interval that
resampled houses would be somewhat wider. The default probe (15 houses x 24 poses) has n >= 300
so that the hidden-target interval is about +-0.05 wide; the CLI warns when n falls below that.
Names of the form `EXPERIMENT_sSEED` (`vlv_yt_s0`) also get `experiment` and `seed` fields.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from omegaconf import OmegaConf
from tqdm.auto import tqdm

from vlv.config import compose_default, load_run_config
from vlv.learn.value_fn import load_value_function
from vlv.nav.agents import value_batch
from vlv.nav.high_level import NUM_VIEWS
from vlv.nav.oracle_values import OracleValueFunction
from vlv.sim.agent import Pose
from vlv.sim.classes import NUM_CLASSES
from vlv.sim.decor import STYLES
from vlv.sim.sim_config import SimConfig
from vlv.sim.world import World

YAWS = tuple(2 * math.pi * k / NUM_VIEWS for k in range(NUM_VIEWS))  # the node scan: view k at 30k degrees
CHANCE = {"within_30": 3 / NUM_VIEWS, "within_60": 5 / NUM_VIEWS, "mean_error_deg": 90.0}
Z90 = 1.6448536269514722   # standard normal quantile for a two-sided 90% interval
MIN_POSES = 300            # the default probe's target size (see the module docstring)


@dataclass(frozen=True)
class ProbePose:
    """One probe: world index, position, target class and the true best of the 12 directions."""

    world: int
    x: float
    y: float
    c: int
    best: int
    dist: float


def best_direction(world: Any, x: float, y: float, c: int, probe_m: float = 1.0) -> int:
    """The direction k (of 12) whose point `probe_m` ahead is geodesically nearest to class c.

    Points off the navigable grid count as infinitely far; -1 when every direction is blocked."""
    field = world.grid.class_distance(c)
    ds = []
    for a in YAWS:
        px, py = x + probe_m * math.cos(a), y + probe_m * math.sin(a)
        ds.append(world.grid.sample_field(field, px, py) if world.grid.is_navigable(px, py) else math.inf)
    return int(np.argmin(ds)) if np.isfinite(ds).any() else -1


def probe_poses(
    worlds: Sequence[Any], per_world: int, seed: int, d_range: tuple[float, float] = (1.5, 8.0),
    probe_m: float = 1.0, tries: int = 50,
) -> list[ProbePose]:
    """Up to `per_world` probes per world, each at a navigable point d_range metres from its class."""
    if per_world < 1:
        raise ValueError(f"per_world must be >= 1, got {per_world}")
    lo, hi = d_range
    if not 0.0 <= lo < hi:
        raise ValueError(f"d_range must be (lo, hi) with 0 <= lo < hi, got {d_range}")
    rng = np.random.default_rng(seed)
    out = []
    for w, world in enumerate(worlds):
        for _ in range(per_world):
            c = int(rng.integers(NUM_CLASSES))
            field = world.grid.class_distance(c)
            for _ in range(tries):
                x, y = world.grid.sample_navigable(rng)
                d = world.grid.sample_field(field, x, y)
                if lo < d < hi:
                    best = best_direction(world, x, y, c, probe_m)
                    if best >= 0:
                        out.append(ProbePose(w, float(x), float(y), c, best, float(d)))
                    break
    return out


def _ranks(a: np.ndarray) -> np.ndarray:
    """Ranks 0..n-1 with ties given their average rank."""
    order = np.argsort(a, kind="stable")
    ranks = np.empty(len(a), dtype=np.float64)
    ranks[order] = np.arange(len(a), dtype=np.float64)
    _, inverse = np.unique(a, return_inverse=True)
    sums = np.bincount(inverse, weights=ranks)
    return (sums / np.bincount(inverse))[inverse]


def rank_correlation(a: Sequence[float], b: Sequence[float]) -> float:
    """Spearman's rank correlation of two sequences (ties averaged); 0 when either is constant."""
    ra, rb = _ranks(np.asarray(a, dtype=np.float64)), _ranks(np.asarray(b, dtype=np.float64))
    if ra.std() == 0 or rb.std() == 0:
        return 0.0
    return float(np.corrcoef(ra, rb)[0, 1])


def wilson_interval(successes: int, n: int, z: float = Z90) -> tuple[float, float]:
    """Wilson score interval [lo, hi] of a binomial fraction (90% by default); (0, 1) when n = 0."""
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"successes must lie in [0, n={n}], got {successes}")
    phat = successes / n
    denom = 1.0 + z * z / n
    centre = (phat + z * z / (2 * n)) / denom
    half = z * math.sqrt(phat * (1 - phat) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


class ProbeFrames(NamedTuple):
    """Everything the camera records at the probes' 12 views: rgb uint8 (P, 12, H, W, 3), depth
    float32 (P, 12, H, W) metres, seg int16 (P, 12, H, W), and visible bool (P, 12) (the view
    shows the probe's target class)."""

    rgb: np.ndarray
    depth: np.ndarray
    seg: np.ndarray
    visible: np.ndarray


def render_probe_frames(
    worlds: Sequence[Any], poses: Sequence[ProbePose], progress: bool = True
) -> ProbeFrames:
    """The 12 node views of every probe with depth and segmentation, rendered once, for value
    functions that see more than RGB (`needs_frames`, `vlv.studies.ceiling`)."""
    rgbs, depths, segs, visible = [], [], [], []
    for p in tqdm(poses, desc="probe views", disable=not progress, leave=False):
        frames = [worlds[p.world].observe(Pose(p.x, p.y, a)) for a in YAWS]
        rgbs.append(np.stack([f.rgb for f in frames]))
        depths.append(np.stack([f.depth for f in frames]))
        segs.append(np.stack([f.seg for f in frames]))
        visible.append([bool(World.visible(f)[p.c]) for f in frames])
    return ProbeFrames(np.stack(rgbs), np.stack(depths), np.stack(segs), np.asarray(visible, dtype=bool))


def render_probes(
    worlds: Sequence[Any], poses: Sequence[ProbePose], progress: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """The 12 node views of every probe, uint8 (P, 12, H, W, 3), and whether each shows the probe's
    target class, bool (P, 12): rendered once, scored by any number of value functions."""
    frames = render_probe_frames(worlds, poses, progress)
    return frames.rgb, frames.visible


def probe_views(worlds: Sequence[Any], poses: Sequence[ProbePose], progress: bool = True) -> np.ndarray:
    """The 12 node views of every probe, uint8 (P, 12, H, W, 3) (`render_probes` without visibility)."""
    return render_probes(worlds, poses, progress)[0]


def _frac(mask: np.ndarray) -> float | None:
    return float(mask.mean()) if mask.size else None


def _ci(mask: np.ndarray) -> list[float] | None:
    """The 90% Wilson interval of a boolean array's mean, as a JSON-ready [lo, hi]."""
    return list(wilson_interval(int(mask.sum()), int(mask.size))) if mask.size else None


def direction_probe(
    value_fn: Any, worlds: Sequence[Any], poses: Sequence[ProbePose], views: np.ndarray | None = None,
    progress: bool = True, visible: np.ndarray | None = None, frames: ProbeFrames | None = None,
) -> dict[str, Any]:
    """Score `value_fn` on the probes: within_30 / within_60 (fractions), within_30_ci (90% Wilson),
    mean_error_deg, contrast, distance_rank_corr, n. `views` are the probes' `probe_views` (rendered
    here when None). `frames` (`render_probe_frames`) supplies views, visibility and, for value
    functions that `needs_frames`, each view's depth and segmentation (rendered here when needed).

    With `visible` (bool (P, 12), from `render_probes`) it adds n_visible, within_30_visible,
    within_30_hidden (with their _ci), shows_target and shows_target_chance (None where a subset
    is empty)."""
    if not poses:
        raise ValueError("direction_probe: no probe poses (no class within range in these worlds?)")
    if frames is None and getattr(value_fn, "needs_frames", False):
        frames = render_probe_frames(worlds, poses, progress)
    if frames is not None:
        views = frames.rgb if views is None else views
        visible = frames.visible if visible is None else visible
    if views is None:
        views = probe_views(worlds, poses, progress)
    errors, contrast, best_values, best_views = [], [], [], []
    for i, (p, rgbs) in enumerate(tqdm(zip(poses, views, strict=True), total=len(poses),
                                       desc="direction probe", disable=not progress, leave=False)):
        if hasattr(value_fn, "bind"):
            value_fn.bind(worlds[p.world])
        extra = {} if frames is None else {"depth": frames.depth[i], "seg": frames.seg[i]}
        values = value_batch(value_fn, rgbs, p.c, np.array([[p.x, p.y, a] for a in YAWS]), **extra)
        k = int(np.argmax(values))
        d = abs(k - p.best) % NUM_VIEWS
        errors.append(min(d, NUM_VIEWS - d))
        contrast.append(float(values.max() - np.median(values)))
        best_values.append(float(values.max()))
        best_views.append(k)
    e = np.asarray(errors)
    step = 360.0 / NUM_VIEWS
    out: dict[str, Any] = {
        "n": int(len(e)),
        "within_30": float(np.mean(e <= 30.0 / step)),
        "within_60": float(np.mean(e <= 60.0 / step)),
        "mean_error_deg": float(step * e.mean()),
        "contrast": float(np.mean(contrast)),
        "distance_rank_corr": rank_correlation(best_values, [-p.dist for p in poses]),
    }
    if visible is not None:
        visible = np.asarray(visible, dtype=bool)
        if visible.shape != (len(poses), NUM_VIEWS):
            raise ValueError(f"visible must have shape ({len(poses)}, {NUM_VIEWS}), got {visible.shape}")
        in_sight = visible.any(axis=1)                                     # (P,)
        shows = visible[np.arange(len(poses)), np.asarray(best_views)]     # (P,) best view shows target
        out.update({
            "n_visible": int(in_sight.sum()),
            "within_30_visible": _frac(e[in_sight] <= 30.0 / step),
            "within_30_hidden": _frac(e[~in_sight] <= 30.0 / step),
            "shows_target": _frac(shows[in_sight]),
            "shows_target_chance": _frac(visible[in_sight].mean(axis=1)),
        })
    out["within_30_ci"] = _ci(e <= 30.0 / step)   # the interval keys come last: the old keys keep their order
    if visible is not None:
        out["within_30_visible_ci"] = _ci(e[in_sight] <= 30.0 / step)
        out["within_30_hidden_ci"] = _ci(e[~in_sight] <= 30.0 / step)
    return out


def name_fields(name: str) -> dict[str, Any]:
    """`experiment` and `seed` of a record named EXPERIMENT_sSEED (`vlv_yt_s0`); {} otherwise."""
    m = re.fullmatch(r"(.+)_s(\d+)", name)
    return {"experiment": m.group(1), "seed": int(m.group(2))} if m else {}


def _load(spec: str) -> Any:
    if spec == "oracle":
        return OracleValueFunction()
    return load_value_function(spec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vlv.studies.probe", description=__doc__.split("\n\n")[0])
    ap.add_argument("value_fns", nargs="+", metavar="NAME=CHECKPOINT",
                    help="value functions to probe: a learner folder or value.ckpt, or 'oracle'")
    ap.add_argument("--split", default="train", help="house split (default: train, as Table S6)")
    ap.add_argument("--houses", type=int, default=15, help="first N houses of the split")
    ap.add_argument("--per-house", type=int, default=24, help="probe poses per house (n >= 300 at 15 houses)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--run", help="a run folder: the houses and image size are the ones it ran with "
                    "(its sim config), in place of the four options below")
    ap.add_argument("--world-seed", type=int, help="sim.world_seed of the runs probed (default 0)")
    ap.add_argument("--one-finish", type=float, help="sim.one_finish of the runs probed (default 0)")
    ap.add_argument("--style", choices=STYLES, help="sim.style of the runs probed (default v1)")
    ap.add_argument("--img-size", type=int, help="px (default 64)")
    args = ap.parse_args(argv)
    flags = {"world_seed": args.world_seed, "one_finish": args.one_finish, "style": args.style,
             "image_size": args.img_size}
    if args.run:
        given = [k for k, v in flags.items() if v is not None]
        if given:
            ap.error(f"--run gives the sim settings; drop {given}")
        sim = SimConfig.of(load_run_config(args.run).sim)
    else:  # a default run's sim, with the options given
        base = compose_default().sim
        sim = SimConfig.of({**OmegaConf.to_container(base, resolve=True),  # type: ignore[dict-item]
                            **{k: v for k, v in flags.items() if v is not None}})
    specs = []
    for item in args.value_fns:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            ap.error(f"{item!r} is not NAME=CHECKPOINT")
        specs.append((name, path))
    value_fns = [(name, _load(path)) for name, path in specs]  # fail on a bad path before rendering

    worlds = [World(h, sim.image_size) for h in sim.split(args.split, args.houses)]
    try:
        poses = probe_poses(worlds, args.per_house, args.seed)
        if len(poses) < MIN_POSES:
            print(f"warning: {len(poses)} probe poses, fewer than {MIN_POSES}: the intervals are wide",
                  file=sys.stderr)
        views, visible = render_probes(worlds, poses)
        print(json.dumps({"name": "chance", **CHANCE}))
        for name, vf in value_fns:
            scores = direction_probe(vf, worlds, poses, views, visible=visible)
            print(json.dumps({"name": name, **name_fields(name), **scores}), flush=True)
    finally:
        for w in worlds:
            w.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
