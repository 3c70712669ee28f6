"""Sweeps that survive a failing job: the job's error is written beside its outputs, the other jobs
run on, and the sweep ends with a list of what failed (Hydra callback, conf/hydra/default.yaml)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger("vlv.sweep")
FAILED = "FAILED.txt"


def failed_jobs(sweep_dir: str | Path) -> list[Path]:
    """Job directories of a sweep that recorded a failure."""
    return sorted(p.parent for p in Path(sweep_dir).glob(f"*/{FAILED}"))


class SweepReport(Callback):
    """At the end of a multirun, report the jobs that failed (their FAILED.txt holds the traceback)."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        failed = failed_jobs(sweep_dir)
        jobs = [p for p in sweep_dir.iterdir() if p.is_dir() and (p / ".hydra").is_dir()]
        if failed:
            log.error("%d of %d sweep jobs failed:\n  %s", len(failed), len(jobs),
                      "\n  ".join(f"{p} (see {p / FAILED})" for p in failed))
        else:
            log.info("all %d sweep jobs finished; compare them with: python -m vlv.compare %s", len(jobs),
                     sweep_dir)
