"""Build a learner from its `model` config and train it with Lightning, resumable from `last.ckpt`.

    learner = build_learner(cfg.model, image_size=cfg.scale.image_size)
    ckpt = fit_learner(learner, loader, out_dir, steps=cfg.model.steps, trainer_cfg=cfg.trainer)
    vf = load_value_function(ckpt)

`fit_learner` saves `<out_dir>/checkpoints/last.ckpt` every `ckpt_every` steps (ModelCheckpoint with
save_last); calling it again on the same `out_dir` resumes from there and continues the global step.
The final weights go to `<out_dir>/value.ckpt` (or `bc.ckpt`), written atomically. `snapshots`
(`model.snapshots`) keeps a copy of the weights at chosen steps, `<out_dir>/snapshots/step_<N>.ckpt`,
for learning curves: each loads like value.ckpt (`vlv.studies.probe`, `vlv.evaluate value_fn=...`).
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
from hydra.utils import get_class
from lightning.pytorch.callbacks import Callback, ModelCheckpoint

from vlv.checkpoints import load_checkpoint
from vlv.schema import TRAINING_KEYS
from vlv.threads import capped_threads


def build_learner(model_cfg: Mapping[str, Any], image_size: int) -> pl.LightningModule:
    """An untrained learner from a `conf/model/*.yaml` config: the class its `_target_` names, given
    every key but the training loop's (`vlv.schema.TRAINING_KEYS`: steps, batch_size, ...)."""
    target = model_cfg.get("_target_")
    if not target:
        raise ValueError(f"model config {model_cfg.get('name')!r} lacks `_target_` (the learner class)")
    cls = get_class(str(target))
    if not (isinstance(cls, type) and issubclass(cls, pl.LightningModule)):
        raise ValueError(f"model._target_={target!r} is not a LightningModule class")
    kwargs = {k: v for k, v in model_cfg.items() if k not in TRAINING_KEYS}
    learner = cls(image_size=int(image_size), **kwargs)
    name = model_cfg.get("name")
    if name is not None and name != getattr(learner, "learner_name", name):
        raise ValueError(f"model.name={name!r} but model._target_={target!r} builds "
                         f"{getattr(learner, 'learner_name', '?')!r}")
    return learner


def fit_learner(
    learner: pl.LightningModule,
    train_dataloaders: Any,
    out_dir: str | Path,
    steps: int,
    trainer_cfg: Mapping[str, Any] | None = None,
    logger: Any = None,
    ckpt_every: int = 500,
    resume: bool = True,
    snapshots: Iterable[int] = (),
) -> Path:
    """Train for `steps` optimizer steps in total (resuming from `last.ckpt`); return the final checkpoint."""
    out_dir = Path(out_dir)
    ckpt_dir = out_dir / "checkpoints"
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    last = ckpt_dir / "last.ckpt"
    targs = dict(trainer_cfg or {})
    targs.setdefault("enable_progress_bar", True)
    targs.setdefault("log_every_n_steps", 10)
    if logger is None:
        logger = pl.loggers.CSVLogger(str(out_dir), name="learner_logs", version="")
    saver = ModelCheckpoint(dirpath=str(ckpt_dir), save_last=True, save_top_k=0,
                            every_n_train_steps=max(1, int(ckpt_every)))
    interrupt = InterruptAtBatchEnd()
    keep = KeepSnapshots(out_dir / "snapshots", snapshots)
    trainer = pl.Trainer(max_steps=int(steps), max_epochs=-1, logger=logger,
                         callbacks=[saver, interrupt, keep], enable_model_summary=False,
                         default_root_dir=str(out_dir), **targs)
    resume_from = str(last) if resume and last.is_file() else None
    if resume_from:  # fresh draws after the resume point rather than the first batches again
        step = int(load_checkpoint(last, "learner checkpoint").get("global_step", 0))
        for loader in _loaders(train_dataloaders):
            loader.reseed(step)
    interrupt.install()
    try:
        with capped_threads():  # one thread unless VLV_TORCH_THREADS says otherwise (vlv.threads)
            trainer.fit(learner, train_dataloaders=train_dataloaders, ckpt_path=resume_from,
                        weights_only=True)
    finally:
        interrupt.restore()
    name = "bc.ckpt" if getattr(learner, "learner_name", "") == "bc" else "value.ckpt"
    _save_atomic(trainer, out_dir / name)
    return out_dir / name


def _save_atomic(trainer: pl.Trainer, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    trainer.save_checkpoint(str(tmp))
    os.replace(tmp, path)


class KeepSnapshots(Callback):
    """Save the weights as `<folder>/step_<N>.ckpt` when the global step reaches each N of `steps`."""

    def __init__(self, folder: Path, steps: Iterable[int]) -> None:
        self.folder, self.steps = Path(folder), sorted({int(s) for s in steps})
        if any(s <= 0 for s in self.steps):
            raise ValueError(f"snapshot steps must be positive, got {self.steps}")

    def on_train_batch_end(self, trainer: pl.Trainer, *args: Any, **kwargs: Any) -> None:
        step = int(trainer.global_step)
        if step in self.steps:
            self.folder.mkdir(parents=True, exist_ok=True)
            _save_atomic(trainer, self.folder / f"step_{step}.ckpt")


class InterruptAtBatchEnd(Callback):
    """Ctrl+C (SIGINT) stops training at the next batch end, through Lightning's graceful shutdown.

    Python raises KeyboardInterrupt wherever the main thread happens to be, and inside a library's
    cleanup code (a `__del__`, a loader's shutdown) it can be swallowed and training goes on to the end.
    Here the signal only sets a flag; the interrupt is raised from the training loop itself. A second
    Ctrl+C interrupts at once, as usual.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def install(self) -> None:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)

    def restore(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    def on_train_batch_end(self, trainer: pl.Trainer, *args: Any, **kwargs: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt


def _loaders(train_dataloaders: Any) -> list[Any]:
    """The `StreamLoader`s inside a loader, a CombinedLoader or a dict/list of loaders."""
    from lightning.pytorch.utilities import CombinedLoader

    if isinstance(train_dataloaders, CombinedLoader):
        train_dataloaders = train_dataloaders.iterables
    if isinstance(train_dataloaders, Mapping):
        train_dataloaders = list(train_dataloaders.values())
    if not isinstance(train_dataloaders, list | tuple):
        train_dataloaders = [train_dataloaders]
    return [d for d in train_dataloaders if hasattr(d, "reseed")]
