"""`python -m vlv.data.pair_sheet --out DIR [--store PATH] [--pairs 12] [--seed 0] [dataset=NAME ...]`

Draws a contact sheet (`<out>/<dataset>_pairs.png`) of randomly sampled consecutive pairs
(I_t, I_t+1) with the true action where the source has it (all views side by side for 4-view
stores). Without `--store`, the dataset is built first under `<out>/store_<name>` from the project
config (the trailing overrides, as vlv.train's: `dataset=syn scale=tiny`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from vlv.data.build import build_dataset
from vlv.data.store import FrameStore
from vlv.paths import CONF_DIR
from vlv.sim.classes import ACTIONS


def contact_sheet(store: FrameStore, out_png: str | Path, pairs: int = 12, seed: int = 0) -> Path:
    """Save a PNG of `pairs` random consecutive pairs from `store`; returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cands = [(v.name, t) for v in store.videos for t in range(v.length - 1)]
    if not cands:
        raise ValueError(f"frame store {store.root} has no consecutive frame pairs to show")
    rng = np.random.default_rng(seed)
    pick = [cands[i] for i in sorted(rng.choice(len(cands), size=min(pairs, len(cands)), replace=False))]
    cols = 2 if store.views == 1 else 1
    rows = int(np.ceil(len(pick) / cols))
    cell_w = 1.5 * (2 * store.views) + 0.4
    fig, axes = plt.subplots(rows, cols, figsize=(cols * cell_w, rows * 1.75), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (name, t) in zip(axes.ravel(), pick, strict=False):
        f = store.frames(name)
        a = store.meta(name, ("action",)).get("action")
        act = ACTIONS[int(a[t])] if a is not None and a[t] >= 0 else "unknown"
        gap = np.full((store.image_size, max(store.image_size // 8, 2), 3), 255, np.uint8)
        row = np.concatenate([*f[t], gap, gap, *f[t + 1]], axis=1)
        ax.imshow(row, interpolation="nearest")
        short = name if len(name) <= 26 else name[:12] + ".." + name[-12:]
        ax.set_title(f"{short} t={t}->{t + 1}: {act}", fontsize=7)
    views = "front | left | back | right" if store.views == 4 else "I_t | I_t+1"
    fig.suptitle(
        f"{store.source}: {len(store.videos)} videos, {store.total_frames} frames ({views})", fontsize=9
    )
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png


def main(argv: list[str] | None = None) -> Path:
    ap = argparse.ArgumentParser(prog="python -m vlv.data.pair_sheet", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--store", help="draw this frame store instead of building the dataset")
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("overrides", nargs="*", metavar="key=value", help="overrides: dataset=syn scale=tiny")
    args = ap.parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.store:
        store = FrameStore(args.store)
        name = store.source
    else:
        from hydra import compose, initialize_config_dir

        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose(config_name="train", overrides=args.overrides)
        name = str(cfg.dataset.name)
        built = build_dataset(cfg.dataset, cfg.scale, cfg.sim, args.out / f"store_{name}")
        if not isinstance(built, FrameStore):
            raise SystemExit(f"dataset {name!r} is a video folder ({built}); show dataset=yt ingests it")
        store = built
    png = contact_sheet(store, args.out / f"{name}_pairs.png", args.pairs, args.seed)
    print(png)
    return png


if __name__ == "__main__":
    main()
