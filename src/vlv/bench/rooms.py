"""`python -m vlv.bench rooms`: how well a view's room type can be recognised from one view.

VLV's values can only point toward a hidden bed if a view tells which kind of room it looks into; this
benchmark measures that percept. Views are rendered at uniformly random navigable poses and yaws of
every E_external house (training) and every E_test house (scoring) of one world. A view's label is the
room type covering most of its labelled pixels (`room_maps.room_type_map`: the room each pixel's
surface belongs to). Three inputs of the same views separate the sources of the cue:

- `rgb`: a small CNN on the image, at each `--sizes` (each rendered natively, as the learners see it);
- `colour`: an MLP on colour statistics only, per-channel histograms of the floor pixels and of the
  wall pixels (structure pixels split by height);
- `objects`: an MLP on which object categories are in view (the 5 targets and 15 context categories,
  each present when it covers at least `MIN_VISIBLE_PIXELS` of the view).

Each is trained with cross-entropy and keeps the epoch of best accuracy on every 10th training view
(never a test view). Reported on E_test: top-1, per-type recall, the confusion matrix (rows true,
columns predicted, counts), and the majority-class baseline. Rendered views are cached per house under
`VLV_ROOT/.cache/vlv/rooms/`, so an interrupted run resumes at the next house and a second run only
trains. The last printed line is one JSON object; `--out` also writes it, after each classifier with
`"complete": false` until the last (and `--plot` the confusion matrices as a picture).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from tqdm.auto import tqdm

from vlv.fileio import write_atomic
from vlv.sim.agent import Pose
from vlv.sim.classes import CONTEXT_CLASSES, ROOM_TYPES, SEG_BACKGROUND, SEG_TARGET_OFFSET, TARGET_CLASSES
from vlv.sim.decor import STYLES
from vlv.sim.house import House
from vlv.sim.room_maps import NONE, back_project, room_type_map
from vlv.sim.splits import SPLITS, make_split
from vlv.sim.world import MIN_VISIBLE_PIXELS, World
from vlv.studies.best_epoch import fit_best_epoch

NUM_TYPES = len(ROOM_TYPES)
CATEGORIES = (*TARGET_CLASSES, *CONTEXT_CLASSES)       # segmentation ids 1..20
HIST_BINS = 8                                          # per colour channel
COLOUR_DIM = 2 * 3 * HIST_BINS                         # floor and wall, R G B
FLOOR_Z = 0.03                                         # metres: structure pixels below are floor
CACHE_VERSION = 1                                      # bump when what a cached view holds changes


@dataclass
class RoomViews:
    """Views with their room-type labels: rgb (N, S, S, 3) uint8, label (N,) int64 ROOM_TYPES index,
    colour (N, COLOUR_DIM) float32 histograms, objects (N, len(CATEGORIES)) float32 presence,
    share (N,) float32 the fraction of the labelled pixels the label covers."""

    rgb: np.ndarray
    label: np.ndarray
    colour: np.ndarray
    objects: np.ndarray
    share: np.ndarray

    def __len__(self) -> int:
        return len(self.label)

    @staticmethod
    def concat(parts: Sequence[RoomViews]) -> RoomViews:
        return RoomViews(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                           ("rgb", "label", "colour", "objects", "share")))


def view_label(rooms: np.ndarray) -> tuple[int, float]:
    """The ROOM_TYPES index covering most labelled pixels of a room-type map, and its share of them;
    (-1, 0.0) when no pixel sees a room."""
    vals = rooms[rooms != NONE].astype(np.int64)
    if vals.size == 0:
        return -1, 0.0
    counts = np.bincount(vals, minlength=NUM_TYPES)
    k = int(counts.argmax())
    return k, float(counts[k] / vals.size)


def colour_features(rgb: np.ndarray, seg: np.ndarray, depth: np.ndarray, pose: Pose,
                    wall_height: float) -> np.ndarray:
    """float32 (COLOUR_DIM,): normalised R, G, B histograms of the floor pixels, then of the wall pixels
    (structure pixels under FLOOR_Z, and between FLOOR_Z and just below the ceiling); zeros where a view
    has none of them. Geometry (how much floor is in view) is left out: only colour."""
    z = back_project(depth, pose.x, pose.y, pose.yaw)[..., 2]
    structure = seg == SEG_BACKGROUND
    out = []
    for mask in (structure & (z < FLOOR_Z), structure & (z >= FLOOR_Z) & (z < wall_height - 0.05)):
        px = rgb[..., :3][mask]
        for ch in range(3):
            h = np.bincount(px[:, ch].astype(np.int64) * HIST_BINS // 256, minlength=HIST_BINS)
            out.append(h / max(len(px), 1))
    return np.concatenate(out).astype(np.float32)


def object_features(seg: np.ndarray, min_pixels: float = MIN_VISIBLE_PIXELS) -> np.ndarray:
    """float32 (len(CATEGORIES),): 1 where a target or context category covers >= `min_pixels` of the view."""
    counts = np.bincount(seg.reshape(-1).astype(np.int64), minlength=SEG_TARGET_OFFSET + len(CATEGORIES))
    frac = counts[SEG_TARGET_OFFSET:SEG_TARGET_OFFSET + len(CATEGORIES)] / seg.size
    return (frac >= min_pixels).astype(np.float32)


def render_house_views(house: House, n: int, img_size: int, seed: int) -> RoomViews:
    """`n` views at random navigable points and yaws of `house` that see at least one room."""
    rng = np.random.default_rng(seed)
    rgb: list[np.ndarray] = []
    colour: list[np.ndarray] = []
    objects: list[np.ndarray] = []
    label: list[int] = []
    share: list[float] = []
    with World(house, img_size) as w:
        while len(label) < n:
            x, y = w.grid.sample_navigable(rng)
            pose = Pose(x, y, float(rng.uniform(0.0, 2 * math.pi)))
            f = w.observe(pose)
            k, s = view_label(room_type_map(house, f.depth, x, y, pose.yaw))
            if k < 0:
                continue
            rgb.append(f.rgb[..., :3])
            label.append(k)
            share.append(s)
            colour.append(colour_features(f.rgb, f.seg, f.depth, pose, house.wall_height))
            objects.append(object_features(f.seg))
    return RoomViews(np.stack(rgb), np.asarray(label, np.int64), np.stack(colour), np.stack(objects),
                     np.asarray(share, np.float32))


def cache_dir() -> Path:
    """Where rendered views are kept: `<root>/.cache/vlv/rooms`, with the root of every run
    (`conf/paths/default.yaml`: VLV_ROOT, else the working directory), beside the stage cache."""
    return Path(os.environ.get("VLV_ROOT") or os.getcwd()) / ".cache" / "vlv" / "rooms"


def render_split(world_seed: int, split: str, n_views: int, img_size: int, seed: int,
                 one_finish: float = 0.0, style: str = "v1", progress: bool = True) -> RoomViews:
    """`n_views` views spread evenly over every house of `split`, each house cached on its own."""
    houses = make_split(world_seed, split, None, one_finish=one_finish, style=style, progress=False)
    per_house = np.full(len(houses), n_views // len(houses))
    per_house[: n_views % len(houses)] += 1
    out = cache_dir()
    out.mkdir(parents=True, exist_ok=True)
    parts = []
    for i, (house, n) in enumerate(tqdm(list(zip(houses, per_house, strict=True)), disable=not progress,
                                        desc=f"render {split} {img_size}px", leave=False)):
        path = out / (f"v{CACHE_VERSION}_w{world_seed}_{split}_h{house.seed}_s{img_size}_n{int(n)}"
                      f"_seed{seed}_f{one_finish:g}_{style}.npz")
        if path.exists():
            try:
                with np.load(path) as z:
                    parts.append(RoomViews(z["rgb"], z["label"], z["colour"], z["objects"], z["share"]))
                continue
            except (OSError, ValueError, KeyError) as e:   # a file cut off mid-write: render it again
                print(f"WARNING: rendered views {path} unreadable ({e}); rendering them again")
        views = render_house_views(house, int(n), img_size, seed * 100_003 + i)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, rgb=views.rgb, label=views.label, colour=views.colour, objects=views.objects,
                 share=views.share)
        os.replace(tmp, path)
        parts.append(views)
    return RoomViews.concat(parts)


class ImageClassifier(nn.Module):
    """Stride-2 3x3 convolutions down to 4 x 4 (widths 16, 32, 32, 64 over the last four, 8 before them
    at 128 px), then two linear layers to one logit per room type: small enough for 50K views on one
    CPU core (about 1.7 ms per 64-px view and 4 ms per 128-px view, forward and backward)."""

    def __init__(self, img_size: int, width: int = 16) -> None:
        super().__init__()
        n_down = int(round(math.log2(img_size / 4)))
        tail = [width, 2 * width, 2 * width, 4 * width]
        chans = [3, *([width // 2] * max(n_down - 4, 0)), *tail[max(4 - n_down, 0):]]
        layers: list[nn.Module] = []
        for a, b in zip(chans[:-1], chans[1:], strict=True):
            layers += [nn.Conv2d(a, b, 3, 2, 1), nn.BatchNorm2d(b), nn.ReLU()]
        self.features = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Flatten(), nn.Linear(chans[-1] * 16, 128), nn.ReLU(), nn.Dropout(0.2),
                                  nn.Linear(128, NUM_TYPES))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x.float() / 255.0 - 0.5))    # (B, 3, S, S) uint8 -> (B, 8)


class FeatureClassifier(nn.Module):
    """An MLP on a feature vector, to one logit per room type."""

    def __init__(self, dim: int, hidden: int = 128) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                                 nn.Linear(hidden, NUM_TYPES))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


def inputs_of(views: RoomViews, inputs: str) -> torch.Tensor:
    if inputs == "rgb":
        return torch.from_numpy(views.rgb).permute(0, 3, 1, 2).contiguous()
    if inputs in ("colour", "objects"):
        return torch.from_numpy(getattr(views, inputs))
    raise ValueError(f"unknown inputs {inputs!r}; expected 'rgb', 'colour' or 'objects'")


def predict(net: nn.Module, x: torch.Tensor, batch: int = 512) -> np.ndarray:
    net.eval()
    with torch.no_grad():
        return torch.cat([net(x[i:i + batch]).argmax(1) for i in range(0, len(x), batch)]).numpy()


def fit_classifier(views: RoomViews, inputs: str, epochs: int, batch: int = 128, lr: float = 1e-3,
                   seed: int = 0, progress: bool = True) -> tuple[nn.Module, dict[str, Any]]:
    """Train a classifier on `views`' `inputs`, keeping the epoch of best accuracy on every 10th view."""
    torch.manual_seed(seed)
    x_all, y_all = inputs_of(views, inputs), torch.from_numpy(views.label)
    net: nn.Module = (ImageClassifier(views.rgb.shape[1]) if inputs == "rgb"
                      else FeatureClassifier(x_all.shape[1]))
    val = np.arange(len(views)) % 10 == 9
    tr_idx, va_idx = np.flatnonzero(~val), np.flatnonzero(val)
    fit = fit_best_epoch(
        net, lambda b: F.cross_entropy(net(x_all[b]), y_all[b]),   # (B, 8) logits vs (B,) types
        lambda: float((predict(net, x_all[va_idx]) == views.label[va_idx]).mean()),
        tr_idx, maximize=True, epochs=epochs, batch=batch, lr=lr, seed=seed, desc=f"fit {inputs}",
        progress=progress)
    return net, {"train_views": int(len(tr_idx)), "val_views": int(len(va_idx)), "epochs": epochs,
                 "best_epoch": fit.epoch, "val_top1": round(fit.score, 4),
                 "val_history": [round(v, 4) for v in fit.history], "fit_cpu_s": round(fit.cpu_s, 1)}


def confusion(true: np.ndarray, pred: np.ndarray) -> np.ndarray:
    """(8, 8) counts, rows the true type, columns the predicted one."""
    return np.bincount(true * NUM_TYPES + pred, minlength=NUM_TYPES ** 2).reshape(NUM_TYPES, NUM_TYPES)


def scores(true: np.ndarray, pred: np.ndarray) -> dict[str, Any]:
    """Top-1, per-type recall (None for a type absent from `true`) and the confusion matrix."""
    cm = confusion(true, pred)
    rows = cm.sum(1)
    recall = {t: (round(float(cm[i, i] / rows[i]), 4) if rows[i] else None) for i, t in enumerate(ROOM_TYPES)}
    return {"top1": round(float((true == pred).mean()), 4), "recall": recall, "confusion": cm.tolist()}


def plot_confusions(results: dict[str, Any], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results)
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.8), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        cm = np.asarray(results[name]["confusion"], dtype=float)
        ax.imshow(cm / np.maximum(cm.sum(1, keepdims=True), 1), vmin=0, vmax=1, cmap="viridis")
        ax.set_title(f"{name}: top-1 {results[name]['top1']:.2f}", fontsize=9)
        ax.set_xticks(range(NUM_TYPES), [t[:5] for t in ROOM_TYPES], rotation=90, fontsize=7)
        ax.set_yticks(range(NUM_TYPES), [t[:5] for t in ROOM_TYPES], fontsize=7)
        ax.set_xlabel("predicted", fontsize=8)
    axes[0][0].set_ylabel("true", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="python -m vlv.bench rooms", description=__doc__.split("\n\n")[0])
    ap.add_argument("--world-seed", type=int, default=0)
    ap.add_argument("--train-views", type=int, default=51_200, help="training views (all the houses of"
                    " --train-splits, evenly)")
    ap.add_argument("--train-splits", nargs="+", default=["external"], choices=("external", "video", "train"),
                    help="splits whose houses train the classifiers (default E_external; adding E_video"
                         " measures what more houses give)")
    ap.add_argument("--test-views", type=int, default=4_000, help="E_test views (all its houses)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128], help="image sizes for the rgb input")
    ap.add_argument("--epochs", type=int, default=8, help="epochs of the image classifier")
    ap.add_argument("--feature-epochs", type=int, default=40, help="epochs of the colour / objects MLPs")
    ap.add_argument("--one-finish", type=float, default=0.0, help="sim.one_finish of the houses")
    ap.add_argument("--style", default="v1", choices=STYLES, help="house style (vlv.sim.decor)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default="", help="also write the JSON here")
    ap.add_argument("--plot", default="", help="write the confusion matrices here (a .png)")
    args = ap.parse_args(argv)
    for name in ("train_views", "test_views", "epochs", "feature_epochs", "threads"):
        if getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    for s in args.sizes:
        if s < 8 or s & (s - 1):
            raise SystemExit(f"--sizes must be powers of two >= 8, got {s}")
    torch.set_num_threads(args.threads)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    out: dict[str, Any] = {"bench": "rooms", "world_seed": args.world_seed, "one_finish": args.one_finish,
                           "style": args.style, "train_splits": args.train_splits,
                           "houses": {**{sp: SPLITS[sp] for sp in args.train_splits}, "test": SPLITS["test"]}}
    results: dict[str, Any] = {}
    render_s: dict[str, float] = {}
    for k, size in enumerate(args.sizes):
        t0 = time.perf_counter()
        total = sum(SPLITS[sp] for sp in args.train_splits)
        shares = [args.train_views * SPLITS[sp] // total for sp in args.train_splits]
        shares[0] += args.train_views - sum(shares)
        train = RoomViews.concat([render_split(args.world_seed, sp, n, size, args.seed, args.one_finish,
                                               args.style)
                                  for sp, n in zip(args.train_splits, shares, strict=True)])
        test = render_split(args.world_seed, "test", args.test_views, size, args.seed + 1, args.one_finish,
                            args.style)
        render_s[str(size)] = round(time.perf_counter() - t0, 1)
        runs = [("rgb", f"rgb_{size}", args.epochs)]
        if k == 0:   # colour and objects do not depend on the image size: once, on the first size
            runs += [("colour", "colour", args.feature_epochs), ("objects", "objects", args.feature_epochs)]
            counts = np.bincount(test.label, minlength=NUM_TYPES)
            majority = int(np.bincount(train.label, minlength=NUM_TYPES).argmax())
            results["majority"] = scores(test.label, np.full_like(test.label, majority))
            out["train_views"], out["test_views"] = len(train), len(test)
            out["test_type_counts"] = dict(zip(ROOM_TYPES, counts.tolist(), strict=True))
            out["label_share_mean"] = round(float(test.share.mean()), 4)
        for inputs, name, epochs in runs:
            net, info = fit_classifier(train, inputs, epochs, seed=args.seed)
            results[name] = {**scores(test.label, predict(net, inputs_of(test, inputs))), "fit": info}
            print(f"{name:8s} top-1 {results[name]['top1']:.3f}  (val {info['val_top1']:.3f}, "
                  f"best epoch {info['best_epoch']}, {info['fit_cpu_s']:.0f} CPU s)")
            if args.out:   # what is done so far, so a run cut off later keeps it
                write_atomic(args.out, json.dumps({**out, "render_s": render_s, "results": results,
                                                   "complete": False}, indent=1, sort_keys=True) + "\n")
    out["render_s"] = render_s
    out["results"] = results
    out["complete"] = True
    print("| input | top-1 | " + " | ".join(ROOM_TYPES) + " |")
    print("| --- " * (NUM_TYPES + 2) + "|")
    for name, r in results.items():
        rec = " | ".join("-" if v is None else f"{v:.2f}" for v in r["recall"].values())
        print(f"| {name} | {r['top1']:.3f} | {rec} |")
    text = json.dumps(out, sort_keys=True)
    if args.out:
        write_atomic(args.out, json.dumps(out, indent=1, sort_keys=True) + "\n")
    if args.plot:
        plot_confusions({k: v for k, v in results.items() if k != "majority"}, args.plot)
    print(text)
    return out


if __name__ == "__main__":
    main()
