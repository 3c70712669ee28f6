"""`python -m vlv.bench labels [--scale small] [--threads N] [--seconds S]`: throughput of the labels stage.

Measures, at the scale's image size and the configured batch sizes and nets (conf/inverse/default.yaml,
conf/detector/ours.yaml): inverse-model training samples/s, pseudo-labelling pairs/s (psi inference),
detector training images/s and detector inference images/s (scores + instance masks). Inputs are random
uint8 images: throughput does not depend on content. The last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from omegaconf import OmegaConf

from vlv.labels.detector import MODEL_KEYS, Detector, DetectorModule
from vlv.labels.inverse import build_inverse, predict_actions
from vlv.paths import CONF_DIR


def load_cfg(scale: str) -> Any:
    """The scale, inverse and detector config groups, resolved together (no Hydra run needed)."""
    path = CONF_DIR / "scale" / f"{scale}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"unknown scale {scale!r}: {path} does not exist")
    cfg = OmegaConf.create({"seed": 0, "sim": {"renderer": "tiny"}, "scale": OmegaConf.load(path)})
    cfg.inverse = OmegaConf.load(CONF_DIR / "inverse" / "default.yaml")
    cfg.detector = OmegaConf.load(CONF_DIR / "detector" / "ours.yaml")
    return OmegaConf.to_container(cfg, resolve=True)


def _timed(fn: Callable[[], int], seconds: float, warmup: int = 1) -> float:
    """Items per second of `fn` (which returns how many items it processed), after `warmup` calls."""
    for _ in range(warmup):
        fn()
    n, t0 = 0, time.perf_counter()
    while True:
        n += fn()
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return n / dt


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="python -m vlv.bench labels", description=__doc__.splitlines()[0])
    ap.add_argument("--scale", default="small", help="tiny | small | medium | paper (sizes and batch sizes)")
    ap.add_argument("--threads", type=int, default=torch.get_num_threads(), help="torch intra-op threads")
    ap.add_argument("--seconds", type=float, default=8.0, help="measuring time per figure")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    cfg = load_cfg(args.scale)
    size = int(cfg["scale"]["image_size"])
    rng = np.random.default_rng(0)
    out: dict[str, Any] = {"bench": "labels", "scale": args.scale, "image_size": size,
                           "threads": args.threads}

    inv = cfg["inverse"]
    model = build_inverse(inv)
    opt = model.configure_optimizers()
    b = int(inv["batch"])
    obs = torch.from_numpy(rng.integers(0, 256, (b, 3, size, size), dtype=np.uint8))
    nxt = torch.from_numpy(rng.integers(0, 256, (b, 3, size, size), dtype=np.uint8))
    act = torch.from_numpy(rng.integers(0, 3, b)).long()

    def inv_step() -> int:
        model.train()
        loss, _ = model._step({"obs": obs, "next_obs": nxt, "action": act})
        opt.zero_grad()
        loss.backward()
        opt.step()
        return b

    out["inverse_train_samples_per_s"] = round(_timed(inv_step, args.seconds), 1)
    pb = 256
    pobs = rng.integers(0, 256, (pb, size, size, 3), dtype=np.uint8)
    out["pseudo_label_pairs_per_s"] = round(_timed(lambda: len(predict_actions(model, pobs, pobs, pb)[0]),
                                                   args.seconds), 1)
    out["inverse"] = {k: inv[k] for k in ("trunk_layers", "width", "batch")}
    print(f"inverse: {out['inverse_train_samples_per_s']} train samples/s, "
          f"{out['pseudo_label_pairs_per_s']} pseudo-label pairs/s", flush=True)

    det_cfg = cfg["detector"]
    module = DetectorModule(**{k: det_cfg[k] for k in MODEL_KEYS if k in det_cfg})
    dopt = module.configure_optimizers()
    db = int(det_cfg["batch"])
    rgb = torch.from_numpy(rng.integers(0, 256, (db, 3, size, size), dtype=np.uint8))
    lab = torch.from_numpy(rng.integers(0, 6, (db, size, size))).long()

    def det_step() -> int:
        module.train()
        loss = torch.nn.functional.cross_entropy(module(rgb), lab, weight=module.class_weights)
        dopt.zero_grad()
        loss.backward()
        dopt.step()
        return db

    out["detector_train_images_per_s"] = round(_timed(det_step, args.seconds), 1)
    det = Detector(module, batch_size=64)
    frames = rng.integers(0, 256, (64, size, size, 3), dtype=np.uint8)
    detect_rate = _timed(lambda: len(det.detect(frames).scores), args.seconds)
    out["detector_detect_images_per_s"] = round(detect_rate, 1)
    out["detector_scores_images_per_s"] = round(_timed(lambda: len(det.scores(frames)), args.seconds), 1)
    out["detector"] = {k: det_cfg[k] for k in ("arch", "width", "depth", "batch")}
    print(f"detector: {out['detector_train_images_per_s']} train images/s, "
          f"{out['detector_detect_images_per_s']} detect images/s", flush=True)
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
