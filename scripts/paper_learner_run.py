"""A short scale=paper learner run: vlv_yt's learner stage (`vlv.learn.learner_stage.train_value_learner`) with the
paper's sizes (224 px frames, `model.arch=paper`, batch 16) for `--steps` updates over a synthetic frame
store with pseudo-label files (as `vlv.bench learn` writes them), then samples/s and the projected time of
the paper's 300K updates. Meant for a GPU machine (`scripts/gpu_check.sh`); it runs on the CPU too, slowly.

    python scripts/paper_learner_run.py [--steps 300] [--compile] [extra Hydra overrides ...]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from vlv.bench.learn import _write_store
from vlv.learn.learner_stage import train_value_learner

CONF = str(Path(__file__).resolve().parents[1] / "conf")
PAPER_UPDATES = 300_000


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--workers", type=int, default=4, help="DataLoader workers over the frame store")
    ap.add_argument("--compile", action="store_true", help="model.compile=true")
    ap.add_argument("overrides", nargs="*", help="more Hydra overrides")
    args = ap.parse_args()
    cuda = torch.cuda.is_available()
    with tempfile.TemporaryDirectory(prefix="vlv_paper_learner_") as tmp:
        overrides = ["+experiment=vlv_yt", "scale=paper", "model.arch=paper", f"model.steps={args.steps}",
                     f"model.num_workers={args.workers}", f"model.ckpt_every={args.steps}",
                     f"model.channels_last={str(cuda).lower()}", f"model.compile={str(args.compile).lower()}",
                     "trainer.enable_progress_bar=false", f"paths.root={tmp}", f"paths.output_dir={tmp}/run"]
        if cuda:
            overrides.append(f"trainer.precision={'bf16' if torch.cuda.is_bf16_supported() else '16'}-mixed")
        with initialize_config_dir(config_dir=CONF, version_base="1.3"):
            cfg = compose(config_name="train", overrides=[*overrides, *args.overrides])
        size, batch = int(cfg.scale.image_size), int(cfg.model.batch_size)
        length = max(64, args.steps * batch // 16 + 2)
        store, labels, _ = _write_store(Path(tmp), videos=16, length=length, size=size)
        t0 = time.perf_counter()
        ckpt = train_value_learner(cfg, store, labels, Path(tmp) / "learner")
        wall = time.perf_counter() - t0
        step = torch.load(ckpt, map_location="cpu", weights_only=False)["global_step"]
    sps = step * batch / wall
    out = {"run": "paper_learner", "device": torch.cuda.get_device_name(0) if cuda else "cpu",
           "image_size": size, "arch": str(cfg.model.arch), "batch": batch, "steps": int(step),
           "compile": bool(args.compile), "precision": str(cfg.trainer.precision), "wall_s": round(wall, 1),
           "samples_per_s": round(sps, 1),
           "projected_300k_updates_h": round(PAPER_UPDATES * batch / sps / 3600.0, 2)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
