"""`python -m vlv.bench learn [--steps N] [--settings ...] [--gpu]`: Double-DQN training throughput.

Trains `DQNLearner` with Lightning for a few steps on (a) the real frame loader, `QuadrupleDataset`
over a frame store written with `vlv.data.store` (2 workers), and (b) the same quadruples held in
memory (`VideoQuadruples`), at the `small` and `paper` network sizes, in samples/s. `loader_over_memory`
is (a)/(b): near 1 means the loader keeps up with training. Each of `--settings` (`eager`,
or flags joined by '+' from channels_last, compile, bf16: `model.channels_last`, `model.compile`,
`trainer.precision=bf16-mixed`, which autocasts on the CPU as well: AMX / AVX512-BF16 run it fast) is
measured in the same interleaved rounds, and `<arch>_<setting>_over_<first>` is its speed over the first.
Batches stay uint8 up to the network, which moves them to its device and normalises there.
`--gpu`: mixed precision (bf16 where supported) and pinned memory on a CUDA device; without one it says
so and measures on the CPU. The last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import numpy as np
import torch

from vlv.data.datasets import QuadrupleDataset
from vlv.data.store import FrameStore
from vlv.learn.datamodule import VideoQuadruples, make_loader
from vlv.learn.dqn import DQNLearner


class _StepTimer(pl.Callback):
    """Wall time from the end of the warm-up steps to the end of training."""

    def __init__(self, warmup: int) -> None:
        self.warmup, self.t0, self.t1, self.timed_steps = warmup, 0.0, 0.0, 0

    def on_train_batch_end(self, trainer: pl.Trainer, *args: Any) -> None:
        if trainer.global_step == self.warmup:
            self._sync(trainer)
            self.t0 = time.perf_counter()
        self.timed_steps = trainer.global_step - self.warmup

    def on_train_end(self, trainer: pl.Trainer, *args: Any) -> None:
        self._sync(trainer)
        self.t1 = time.perf_counter()

    @staticmethod
    def _sync(trainer: pl.Trainer) -> None:
        if torch.cuda.is_available() and trainer.strategy.root_device.type == "cuda":
            torch.cuda.synchronize()


def _write_store(root: Path, videos: int, length: int, size: int, seed: int = 0) -> tuple[Path, Path, list]:
    """A frame store of random-texture videos plus pseudo-label files (as vlv.data / vlv.labels write)."""
    rng = np.random.default_rng(seed)
    store = FrameStore.create(root / "store", source="bench", image_size=size, views=1)
    labels = root / "labels"
    labels.mkdir(parents=True, exist_ok=True)
    frames_all = []
    for v in range(videos):
        frames = rng.integers(0, 256, (length, 1, size, size, 3), dtype=np.uint8)
        store.write_video(f"bench{v:03d}", frames)
        action = rng.integers(0, 3, length - 1).astype(np.int64)
        reward = (rng.random((length, 5)) < 0.1).astype(np.float32)
        np.savez(labels / f"bench{v:03d}.npz", action=action, action_conf=np.ones(length - 1, np.float32),
                 reward=reward)
        frames_all.append((frames[:, 0], action, reward))
    return root / "store", labels, frames_all


# model.channels_last, model.compile, trainer.precision=bf16-mixed
FLAGS = ("channels_last", "compile", "bf16")


def parse_setting(name: str) -> set[str]:
    """`eager` (none) or flags joined by '+', e.g. `channels_last+compile`; a ValueError otherwise."""
    flags = set() if name == "eager" else set(name.split("+"))
    if not flags <= set(FLAGS) or (name != "eager" and "" in name.split("+")):
        raise ValueError(f"setting {name!r}: expected 'eager' or flags joined by '+' from {FLAGS}")
    return flags


def _train_rate(learner: DQNLearner, loader: Any, steps: int, warmup: int,
                trainer_kw: dict[str, Any]) -> float:
    """Samples/s over `steps` Lightning training steps after `warmup` untimed ones (compiling, if any,
    happens in the warm-up steps)."""
    timer = _StepTimer(warmup)
    trainer = pl.Trainer(max_steps=warmup + steps, max_epochs=-1, logger=False, enable_checkpointing=False,
                         enable_model_summary=False, enable_progress_bar=False, callbacks=[timer],
                         **trainer_kw)
    trainer.fit(learner, train_dataloaders=loader)
    return timer.timed_steps * loader.batch_size / max(timer.t1 - timer.t0, 1e-9)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="python -m vlv.bench learn", description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10, help="timed training steps per setting")
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=2, help="interleaved repeats; the best of each is kept")
    ap.add_argument("--batch", type=int, default=16, help="minibatch (paper: 16)")
    ap.add_argument("--image-size", type=int, default=64)
    ap.add_argument("--archs", default="small,paper")
    ap.add_argument("--workers", type=int, default=2, help="DataLoader workers over the frame store")
    ap.add_argument("--threads", type=int, default=1,
                    help="torch threads; 1 beats 2 on 2 shared cores with 2 loader workers (10x under load)")
    ap.add_argument("--gpu", action="store_true",
                    help="CUDA: mixed precision (bf16 if supported), pinned memory; falls back to the CPU")
    ap.add_argument("--settings", default="eager,channels_last",
                    help=f"comma list of 'eager' or '+'-joined flags from {FLAGS}; ratios are to the first")
    args = ap.parse_args(argv)
    settings = [x.strip() for x in args.settings.split(",") if x.strip()]
    try:
        flags_of = {st: parse_setting(st) for st in settings}
    except ValueError as e:
        raise SystemExit(f"--settings: {e}") from None
    if not settings:
        raise SystemExit("--settings: give at least one setting")
    logging.getLogger("lightning.pytorch").setLevel(logging.ERROR)
    torch.set_num_threads(max(1, args.threads))
    gpu = bool(args.gpu)
    if gpu and not torch.cuda.is_available():
        print("--gpu: no CUDA device here (torch.cuda.is_available() is False): measuring on the CPU instead",
              file=sys.stderr, flush=True)
        gpu = False
    trainer_kw: dict[str, Any] = {"accelerator": "gpu" if gpu else "cpu", "devices": 1}
    if gpu:  # the GPU path always trains in mixed precision; on the CPU it is the bf16 flag
        trainer_kw["precision"] = "bf16-mixed" if torch.cuda.is_bf16_supported() else "16-mixed"
    total = (args.warmup + args.steps) * args.batch
    result: dict[str, Any] = {"bench": "learn", "device": torch.cuda.get_device_name(0) if gpu else "cpu",
                              "gpu_requested": bool(args.gpu), "batch": args.batch,
                              "image_size": args.image_size, "steps": args.steps, "workers": args.workers,
                              "threads": torch.get_num_threads(), "settings": settings,
                              "precision": trainer_kw.get("precision", "32-true")}
    with tempfile.TemporaryDirectory(prefix="vlv_bench_learn_") as tmp:
        store, labels, videos = _write_store(Path(tmp), videos=8, length=max(32, total // 8 + 2),
                                             size=args.image_size)
        real = QuadrupleDataset(store, labels)
        frames, actions, rewards = zip(*videos, strict=True)
        memory = VideoQuadruples(list(frames), list(actions), list(rewards))
        loader: torch.utils.data.DataLoader = make_loader(real, args.batch, 20, args.workers)
        t0 = time.perf_counter()
        n = sum(len(b["obs"]) for b in loader)
        result["loader_alone_sps"] = round(n / (time.perf_counter() - t0), 1)
        print(f"frame loader alone: {result['loader_alone_sps']:8.1f} samples/s")
        for arch in [a.strip() for a in args.archs.split(",") if a.strip()]:
            rates = {(st, kind): 0.0 for st in settings for kind in ("memory", "loader")}
            for _ in range(args.rounds):  # interleaved rounds, best of each: shared cores make timings noisy
                for st in settings:
                    flags = flags_of[st]
                    kw = dict(trainer_kw)
                    if "bf16" in flags and not gpu:
                        kw["precision"] = "bf16-mixed"
                    for kind, ds, workers in (("memory", memory, 0), ("loader", real, args.workers)):
                        torch.manual_seed(0)
                        learner = DQNLearner(arch=arch, image_size=args.image_size,
                                             channels_last="channels_last" in flags,
                                             compile="compile" in flags)
                        loader = make_loader(ds, args.batch, args.warmup + args.steps + 1, workers)
                        if gpu:
                            loader = torch.utils.data.DataLoader(
                                ds, batch_size=args.batch, sampler=loader.sampler, num_workers=workers,
                                pin_memory=True, drop_last=True, persistent_workers=workers > 0)
                        rate = _train_rate(learner, loader, args.steps, args.warmup, kw)
                        rates[st, kind] = max(rates[st, kind], rate)
                        print(f"{arch:>5} {st:>21} {kind:>6}: {rate:8.1f} samples/s", flush=True)
            for i, st in enumerate(settings):
                name = arch if i == 0 else f"{arch}_{st}"
                result[f"{name}_memory_sps"] = round(rates[st, "memory"], 1)
                result[f"{name}_loader_sps"] = round(rates[st, "loader"], 1)
                result[f"{name}_loader_over_memory"] = round(
                    rates[st, "loader"] / max(rates[st, "memory"], 1e-9), 3)
                if i:
                    base = max(rates[settings[0], "memory"], 1e-9)
                    result[f"{arch}_{st}_over_{settings[0]}"] = round(rates[st, "memory"] / base, 3)
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
