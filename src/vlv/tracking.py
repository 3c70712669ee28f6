"""Experiment tracking: W&B (offline by default) and CSV loggers for Lightning, one run per job.

Runs are grouped by `experiment_name` and tagged with the ablation, so the dashboard compares table rows.
`wandb sync <run dir>/wandb/offline-run-*` uploads an offline run later.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf


def stage_loggers(cfg: DictConfig, run_dir: Path, stage: str) -> list[Any]:
    """The loggers `cfg.logger` builds (`_target_: vlv.tracking.make_loggers`, partial) for one stage."""
    build = instantiate(cfg.logger, _convert_="all")
    return cast(list[Any], build(cfg, Path(run_dir), stage))


def make_loggers(cfg: DictConfig, run_dir: Path, stage: str, *, csv: bool, tensorboard: bool,
                 wandb: Mapping[str, Any] | None) -> list[Any]:
    """Lightning loggers for one training stage of a run: CSV, TensorBoard and W&B as asked (`wandb`:
    project, mode, group, tags; None or mode=disabled: none)."""
    from lightning.pytorch.loggers import CSVLogger, TensorBoardLogger, WandbLogger

    loggers: list[Any] = []
    if csv:
        loggers.append(CSVLogger(save_dir=str(run_dir / "logs"), name=stage, version=""))
    if tensorboard:
        loggers.append(TensorBoardLogger(save_dir=str(run_dir / "tb"), name=stage, version=""))
    if wandb and wandb["mode"] != "disabled":
        quiet_wandb()
        ablation = OmegaConf.select(cfg, "ablation.name", default="none")
        loggers.append(
            WandbLogger(
                project=wandb["project"],
                name=f"{cfg.experiment_name}-{stage}-s{cfg.seed}",
                group=str(wandb["group"]),
                job_type=stage,
                tags=[*list(wandb["tags"]), f"ablation:{ablation}", f"scale:{cfg.scale.name}"],
                save_dir=str(run_dir),
                # the mode goes straight to wandb.init: Lightning's `offline=True` sets the legacy
                # WANDB_MODE=dryrun, which after an earlier wandb.init in the same sweep process
                # asked for a login (no API key) instead of running offline
                mode=wandb["mode"],
                config=OmegaConf.to_container(cfg, resolve=True),
            )
        )
    return loggers


def quiet_wandb() -> None:
    """W&B's console output off unless `WANDB_SILENT=false` (its own setting, set before its first run so
    that the warnings it prints while checking settings are silenced too)."""
    os.environ.setdefault("WANDB_SILENT", "true")
    if os.environ["WANDB_SILENT"].lower() in ("true", "1"):
        import wandb

        wandb.setup(wandb.Settings(silent=True))


def finish_wandb() -> None:
    """Close the current W&B run (each stage opens its own)."""
    try:
        import wandb

        if wandb.run is not None:
            wandb.finish()
    except ImportError:  # pragma: no cover - wandb is a dependency
        pass


def log_summary(cfg: DictConfig, run_dir: Path, metrics: dict[str, Any]) -> None:
    """Log the evaluation summary of a run as its own W&B run (job_type=evaluate) for the dashboard."""
    wcfg = cfg.logger.get("wandb")
    if not wcfg or wcfg.mode == "disabled":
        return
    import wandb

    quiet_wandb()
    ablation = OmegaConf.select(cfg, "ablation.name", default="none")
    run = wandb.init(
        project=wcfg.project,
        name=f"{cfg.experiment_name}-evaluate-s{cfg.seed}",
        group=str(cfg.experiment_name),
        job_type="evaluate",
        tags=[*list(wcfg.tags), f"ablation:{ablation}", f"scale:{cfg.scale.name}"],
        dir=str(run_dir),
        mode=wcfg.mode,
        config=cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True)),
        reinit="finish_previous",
    )
    flat = {}
    for mode, vals in metrics.get("summary", {}).items():
        for k, v in vals.items():
            if not isinstance(v, list):
                flat[f"{mode}/{k}"] = v
    run.summary.update(flat)
    run.finish()
